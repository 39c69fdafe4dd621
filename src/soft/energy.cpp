#include "jampack/soft/energy.h"

#include "jampack/core/error.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace jampack {

EnergyResult ComputeEnergy(const Packing& packing, const ContactLaw& law, const VerletList& list,
                           bool with_contacts) {
  std::string why;
  if (!law.IsValid(&why)) throw Error("energy: " + why);
  if (list.NeedsRebuild(packing))
    throw Error("energy: neighbour list is out of date for this packing (call VerletList::Update)");

  const std::size_t n = packing.size();
  const Box& box = packing.box;
  const std::vector<Vec3>& x = packing.position;
  const std::vector<double>& R = packing.radius;

  EnergyResult out;
  out.force.assign(n, Vec3::Zero());
  Mat3 virial = Mat3::Zero();  // sum F_n r n n^T [J]
  NormalResponse nr;
  for (const NeighborPair& p : list.pairs()) {
    const Vec3 raw = x[p.j] - x[p.i];
    const Vec3 d = box.MinimumImage(raw);  // branch vector i -> j [m]
    const double sum = R[p.i] + R[p.j];
    const double r2 = d.squaredNorm();
    if (r2 >= sum * sum) continue;  // no overlap: skip the sqrt
    const double r = std::sqrt(r2);
    if (!law.Evaluate(R[p.i], R[p.j], sum - r, &nr)) continue;
    const Vec3 f = (nr.force / r) * d;  // force on j from i [N]
    out.energy += nr.energy;
    out.force[p.j] += f;
    out.force[p.i] -= f;
    virial += f * d.transpose();
    ++out.n_contacts;
    out.max_overlap = std::max(out.max_overlap, 2.0 * (sum - r) / sum);
    if (with_contacts) {
      PairContact c;
      c.i = p.i;
      c.j = p.j;
      c.overlap = sum - r;
      c.normal_force = nr.force;
      c.stiffness = nr.stiffness;
      c.branch = d;
      Vec3 s = box.ToFractional(d - raw);  // d = raw + h*shift
      for (int k = 0; k < 3; ++k) s[k] = std::nearbyint(s[k]);
      c.shift = s;
      out.contacts.push_back(c);
    }
  }
  out.stress = virial / box.Volume();
  out.pressure = out.stress.trace() / 3.0;
  return out;
}

std::vector<Contact> ToContacts(const EnergyResult& result) {
  std::vector<Contact> v;
  v.reserve(result.contacts.size());
  for (const PairContact& pc : result.contacts) {
    Contact c;
    c.i = static_cast<Index>(pc.i);
    c.j = static_cast<Index>(pc.j);
    c.shift = pc.shift;
    c.normal_force = pc.normal_force;
    v.push_back(c);
  }
  return v;
}

}  // namespace jampack
