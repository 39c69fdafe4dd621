#pragma once
// Percolating force chains as in the seed paper (physics.md section 5, its Fig. 3):
// from every grain of the top layer, repeatedly follow the contact of largest force that leads
// to a grain below (its branch vector points down along the axis), using only forces above the
// mean contact force; keep the paths that span the sample from top to bottom.
//
// The box is periodic, so "top" and "bottom" are in the unwrapped frame of each path: a path
// starts at a grain whose wrapped coordinate along the axis is in [L - layer, L) and spans when
// its unwrapped coordinate (start plus the branch vectors followed) reaches the bottom layer
// [0, layer). Paths only descend, so they cannot loop. Two starts may merge into the same path
// below; each spanning start is reported as one chain, and the union of their grains and
// contacts gives the fractions.
#include "jampack/core/packing.h"
#include "jampack/soft/energy.h"

#include <cstddef>
#include <string>
#include <vector>

namespace jampack {

struct ForceChainOptions {
  int axis = 2;                // 0 = x, 1 = y, 2 = z: the direction of "down"
  double layer = 1.0;          // thickness of the top and bottom layers [mean diameters]
  bool above_mean_only = true; // follow only forces strictly above the mean contact force
  bool IsValid(std::string* why) const;
};

struct ForceChain {
  std::vector<std::size_t> grains;    // top to bottom
  std::vector<std::size_t> contacts;  // indices into the contact list, one per step
  double total_force = 0.0;           // sum of the followed contact forces [N]
  double mean_force = 0.0;            // total_force / steps [N]
};

struct ForceChains {
  std::vector<ForceChain> chains;   // the spanning paths, in order of their starting grain
  std::size_t top_grains = 0;       // grains in the top layer (path starts)
  double mean_force = 0.0;          // mean contact force [N]
  std::size_t chain_grains = 0;     // distinct grains on some chain
  std::size_t chain_contacts = 0;   // distinct contacts on some chain
  double grain_fraction = 0.0;      // chain_grains / N
  double load_fraction = 0.0;       // force on chain contacts / force on all contacts
  double mean_length = 0.0;         // grains per chain (0 without chains)
  std::vector<char> on_chain;       // per grain: 1 if on some chain
};

// contacts: force-bearing contacts (branch = x_j image - x_i); force: one magnitude per contact
// [N] (normal force, or total force with friction). Throws Error for mismatched sizes, invalid
// packing/options, a contact index out of range or a negative/non-finite force.
ForceChains FindForceChains(const Packing& packing, const std::vector<PairContact>& contacts,
                            const std::vector<double>& force, const ForceChainOptions& options = {});

}  // namespace jampack
