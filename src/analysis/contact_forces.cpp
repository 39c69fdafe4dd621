#include "jampack/analysis/contact_forces.h"

#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/stiffness/moduli.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace jampack {
namespace {

// A zero-force contact (i, j) whose branch vector is `branch`; shift from branch = raw + h*shift.
PairContact ZeroForceContact(const Packing& p, std::size_t i, std::size_t j, const Vec3& branch) {
  PairContact c;
  c.i = i;
  c.j = j;
  c.branch = branch;
  Vec3 s = p.box.ToFractional(branch - (p.position[j] - p.position[i]));
  for (int k = 0; k < 3; ++k) s[k] = std::nearbyint(s[k]);
  c.shift = s;
  c.overlap = p.radius[i] + p.radius[j] - branch.norm();
  return c;
}

// Case 2: the stored contacts that carry a force, geometry from the positions.
std::vector<PairContact> StoredForceContacts(const State& state) {
  const Packing& p = state.packing;
  std::vector<PairContact> out;
  for (const Contact& s : state.contacts) {
    if (!(s.normal_force > 0.0)) continue;
    const Index n = static_cast<Index>(p.size());
    if (s.i < 0 || s.j < 0 || s.i >= n || s.j >= n || s.i == s.j)
      throw Error("contact forces: stored contact (" + std::to_string(s.i) + ", " + std::to_string(s.j) +
                  ") names a particle outside 0..N-1 = " + std::to_string(n - 1) + " or itself");
    PairContact c;
    c.i = static_cast<std::size_t>(std::min(s.i, s.j));
    c.j = static_cast<std::size_t>(std::max(s.i, s.j));
    const Vec3 shift = s.i < s.j ? s.shift : Vec3(-s.shift);  // keep r_j(image) - r_i for i < j
    c.shift = shift;
    c.branch = p.position[c.j] + p.box.h() * shift - p.position[c.i];
    c.overlap = p.radius[c.i] + p.radius[c.j] - c.branch.norm();
    c.normal_force = s.normal_force;
    out.push_back(c);
  }
  std::sort(out.begin(), out.end(),
            [](const PairContact& a, const PairContact& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
  return out;
}

}  // namespace

std::vector<PairContact> GeometricContacts(const Packing& packing) {
  const ContactNetwork net = FindContacts(packing);
  std::vector<PairContact> out;
  out.reserve(net.pairs.size());
  for (const auto& [i, j] : net.pairs)
    out.push_back(ZeroForceContact(packing, i, j, packing.box.MinimumImage(packing.position[j] - packing.position[i])));
  return out;
}

std::vector<PairContact> StateContactForces(const State& state, const ContactLaw& law) {
  std::string why;
  if (!state.packing.IsValid(&why)) throw Error("contact forces: " + why);
  if (!law.IsValid(&why)) throw Error("contact forces: " + why);
  std::vector<PairContact> forces = ForceContacts(state.packing, law);  // case 1
  for (const PairContact& c : forces)
    if (c.overlap > kRoundOffOverlap * (state.packing.radius[c.i] + state.packing.radius[c.j])) return forces;
  forces = StoredForceContacts(state);  // case 2
  if (!forces.empty()) return forces;
  return GeometricContacts(state.packing);  // case 3
}

std::vector<int> ContactCoordination(std::size_t n, const std::vector<PairContact>& contacts) {
  std::vector<int> z(n, 0);
  for (const PairContact& c : contacts) {
    if (c.i >= n || c.j >= n)
      throw Error("coordination: contact (" + std::to_string(c.i) + ", " + std::to_string(c.j) +
                  ") names a particle >= n = " + std::to_string(n));
    ++z[c.i];
    ++z[c.j];
  }
  return z;
}

std::vector<char> ContactRattlers(std::size_t n, const std::vector<PairContact>& contacts, int min_contacts) {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  pairs.reserve(contacts.size());
  for (const PairContact& c : contacts) pairs.emplace_back(c.i, c.j);
  return RecursiveRattlers(n, pairs, min_contacts);
}

}  // namespace jampack
