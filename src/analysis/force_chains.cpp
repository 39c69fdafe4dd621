#include "jampack/analysis/force_chains.h"

#include "jampack/core/error.h"

#include <cmath>
#include <limits>
#include <sstream>

namespace jampack {

bool ForceChainOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (axis < 0 || axis > 2) s << "force chains: axis must be 0, 1 or 2 (x, y, z), got " << axis;
  else if (!std::isfinite(layer) || !(layer > 0.0))
    s << "force chains: layer thickness must be finite and > 0 mean diameters (got " << layer << ")";
  if (s.str().empty()) return true;
  if (why) *why = s.str();
  return false;
}

ForceChains FindForceChains(const Packing& packing, const std::vector<PairContact>& contacts,
                            const std::vector<double>& force, const ForceChainOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (!packing.IsValid(&why)) throw Error("force chains: " + why);
  // Layers along the axis: the cell's height along z is h_zz in any cell of LAMMPS's form (only c
  // has a z component); along x or y the cell must be orthorhombic.
  if (!(packing.box.IsOrthorhombic() || (packing.box.IsUpperTriangular() && options.axis == 2)))
    throw Error("force chains: along x or y the box must be orthorhombic (along z any upper-triangular cell)");
  if (force.size() != contacts.size()) {
    std::ostringstream s;
    s << "force chains: " << force.size() << " forces for " << contacts.size() << " contacts";
    throw Error(s.str());
  }
  const std::size_t n = packing.size();
  ForceChains out;
  out.on_chain.assign(n, 0);
  if (contacts.empty()) return out;

  // Per-grain adjacency: (contact index, +1 if the grain is i, -1 if j) so that the branch
  // vector towards the other grain is sign * branch.
  std::vector<std::vector<std::pair<std::size_t, int>>> adj(n);
  double sum = 0.0;
  for (std::size_t c = 0; c < contacts.size(); ++c) {
    const PairContact& k = contacts[c];
    if (k.i >= n || k.j >= n || k.i == k.j) {
      std::ostringstream s;
      s << "force chains: contact " << c << " joins grains " << k.i << " and " << k.j << " of " << n;
      throw Error(s.str());
    }
    if (!std::isfinite(force[c]) || force[c] < 0.0) {
      std::ostringstream s;
      s << "force chains: force of contact " << c << " is " << force[c] << " (must be finite and >= 0)";
      throw Error(s.str());
    }
    adj[k.i].push_back({c, +1});
    adj[k.j].push_back({c, -1});
    sum += force[c];
  }
  out.mean_force = sum / static_cast<double>(contacts.size());
  const double threshold = options.above_mean_only ? out.mean_force : -1.0;

  const int a = options.axis;
  const double L = packing.box.h()(a, a);
  const double layer = options.layer * 2.0 * packing.MeanRadius();
  std::vector<char> contact_on(contacts.size(), 0);
  for (std::size_t start = 0; start < n; ++start) {
    double z = packing.box.Wrap(packing.position[start])(a);
    if (z < L - layer) continue;
    ++out.top_grains;
    ForceChain chain;
    chain.grains.push_back(start);
    std::size_t g = start;
    while (z >= layer) {
      // The contact of largest force to a grain below (strictly descending along the axis).
      std::size_t best = std::numeric_limits<std::size_t>::max();
      double best_force = threshold;
      for (const auto& [c, sign] : adj[g]) {
        if (sign * contacts[c].branch(a) < 0.0 && force[c] > best_force) {
          best_force = force[c];
          best = c;
        }
      }
      if (best == std::numeric_limits<std::size_t>::max()) break;
      const PairContact& k = contacts[best];
      const int sign = (k.i == g) ? +1 : -1;
      z += sign * k.branch(a);
      g = (k.i == g) ? k.j : k.i;
      chain.grains.push_back(g);
      chain.contacts.push_back(best);
      chain.total_force += best_force;
    }
    if (z >= layer) continue;  // did not reach the bottom layer
    chain.mean_force = chain.contacts.empty() ? 0.0 : chain.total_force / chain.contacts.size();
    for (std::size_t gi : chain.grains) out.on_chain[gi] = 1;
    for (std::size_t c : chain.contacts) contact_on[c] = 1;
    out.chains.push_back(std::move(chain));
  }
  double chain_load = 0.0, length = 0.0;
  for (std::size_t c = 0; c < contacts.size(); ++c)
    if (contact_on[c]) {
      ++out.chain_contacts;
      chain_load += force[c];
    }
  for (char on : out.on_chain) out.chain_grains += on;
  for (const ForceChain& ch : out.chains) length += static_cast<double>(ch.grains.size());
  out.grain_fraction = static_cast<double>(out.chain_grains) / static_cast<double>(n);
  out.load_fraction = sum > 0.0 ? chain_load / sum : 0.0;
  out.mean_length = out.chains.empty() ? 0.0 : length / static_cast<double>(out.chains.size());
  return out;
}

}  // namespace jampack
