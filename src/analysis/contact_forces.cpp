#include "jampack/analysis/contact_forces.h"

#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/stiffness/moduli.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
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

namespace {

// The stored tangential forces of a frictional state onto the list (pair and image must match).
std::vector<PairContact> WithTangential(const State& state, std::vector<PairContact> list) {
  if (!HasTangentialForces(state)) return list;
  std::map<std::tuple<std::size_t, std::size_t, long, long, long>, Vec3> stored;
  for (const Contact& s : state.contacts) {
    const bool flip = s.i > s.j;
    const Vec3 shift = flip ? Vec3(-s.shift) : s.shift;
    stored[{std::size_t(std::min(s.i, s.j)), std::size_t(std::max(s.i, s.j)), std::lround(shift[0]),
            std::lround(shift[1]), std::lround(shift[2])}] = flip ? Vec3(-s.tangential) : s.tangential;
  }
  for (PairContact& c : list) {
    auto it = stored.find({c.i, c.j, std::lround(c.shift[0]), std::lround(c.shift[1]), std::lround(c.shift[2])});
    if (it != stored.end()) c.tangential = it->second;
  }
  return list;
}

}  // namespace

bool HasTangentialForces(const State& state) {
  return std::any_of(state.contacts.begin(), state.contacts.end(),
                     [](const Contact& c) { return c.tangential != Vec3::Zero(); });
}

std::vector<PairContact> StateContactForces(const State& state, const ContactLaw& law) {
  std::string why;
  if (!state.packing.IsValid(&why)) throw Error("contact forces: " + why);
  if (!law.IsValid(&why)) throw Error("contact forces: " + why);
  std::vector<PairContact> forces = ForceContacts(state.packing, law);  // case 1
  for (const PairContact& c : forces)
    if (c.overlap > kRoundOffOverlap * (state.packing.radius[c.i] + state.packing.radius[c.j]))
      return WithTangential(state, std::move(forces));
  forces = StoredForceContacts(state);  // case 2
  if (!forces.empty()) return WithTangential(state, std::move(forces));
  return WithTangential(state, GeometricContacts(state.packing));  // case 3
}

Mat3 ContactStress(const Packing& packing, const std::vector<PairContact>& contacts) {
  Mat3 sigma = Mat3::Zero();
  for (const PairContact& c : contacts) {
    const Vec3 fj = c.normal_force * c.branch / c.branch.norm() - c.tangential;  // on j
    sigma += fj * c.branch.transpose();
  }
  return sigma / packing.box.Volume();
}

double ResidualTorque(const Packing& packing, const std::vector<PairContact>& contacts) {
  const std::size_t n = packing.size();
  std::vector<Vec3> t(n, Vec3::Zero());
  double sum = 0.0;
  bool any = false;
  for (const PairContact& c : contacts) {
    if (c.i >= n || c.j >= n) throw Error("residual torque: a contact names a particle beyond n");
    const Vec3 b = c.branch / c.branch.norm();
    t[c.i] += packing.radius[c.i] * b.cross(c.tangential);
    t[c.j] += packing.radius[c.j] * b.cross(c.tangential);
    sum += c.normal_force;
    any = any || c.tangential != Vec3::Zero();
  }
  if (!any || !(sum > 0.0)) return 0.0;
  const double mean = sum / double(contacts.size());
  double mx = 0.0;
  for (std::size_t i = 0; i < n; ++i) mx = std::max(mx, t[i].norm() / (packing.radius[i] * mean));
  return mx;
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
