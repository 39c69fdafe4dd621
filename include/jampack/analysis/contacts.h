#pragma once
// Contact network of a packing from geometry: pairs whose surface gap is below a tolerance,
// rattler removal, coordination and the isostatic count.
#include "jampack/core/packing.h"

#include <string>
#include <utility>
#include <vector>

namespace jampack {

struct ContactNetworkOptions {
  // Two spheres touch when gap = r_ij - (R_i + R_j) < gap_tolerance * (R_i + R_j). Default 1e-9:
  // hard-sphere packings at reduced pressure 1e12 have contact gaps ~1e-12 of a diameter.
  // For soft (overlapping) packings any overlap counts (gap < 0 always passes).
  double gap_tolerance = 1e-9;
  // A particle with fewer than this many contacts (among non-rattlers) is a rattler; removed
  // recursively. d + 1 = 4 for frictionless spheres in 3-D.
  int min_contacts = 4;
  // Strains of the cell relaxed with the positions, counted as degrees of freedom by the
  // isostatic count: 0 (fixed cell) or kCellShapeStrains (the shape relaxed).
  int cell_strains = 0;
  bool IsValid(std::string* why) const;
};

// The five shape strains of a periodic cell (all six at a prescribed pressure, whose volume
// strain the pressure fixes): what a relaxed cell adds to the isostatic count.
constexpr int kCellShapeStrains = 5;

// N_c - [3 (N' - 1) + 1 + cell_strains]: the isostatic excess of a periodic frictionless network
// of N' non-rattlers and N_c contacts among them (0 without a backbone).
long IsostaticExcess(std::size_t contacts_nonrattler, std::size_t n_nonrattlers, int cell_strains = 0);

struct ContactNetwork {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;  // i < j, all contacts
  std::vector<double> gap;            // relative gap of each pair (negative = overlap)
  std::vector<int> degree;            // contacts of each particle (all contacts)
  std::vector<char> rattler;          // 1 for rattlers
  std::size_t n_rattlers = 0;
  std::size_t n_nonrattlers = 0;      // N'
  std::size_t contacts_nonrattler = 0;  // contacts among non-rattlers, N_c
  double z_mean = 0.0;                // 2 * pairs / N
  double z_nonrattler = 0.0;          // 2 N_c / N'
  double rattler_fraction = 0.0;
  // IsostaticExcess (with the options' cell strains): 0 means exactly isostatic for a periodic
  // frictionless packing; negative means hypostatic (not jammed).
  long isostatic_excess = 0;
};

ContactNetwork FindContacts(const Packing& packing, const ContactNetworkOptions& options = {});

// Recursive rattler removal on any contact list (pairs of particle indices < n): a particle with
// fewer than min_contacts contacts among the current non-rattlers is a rattler; removing one
// lowers its neighbours' counts, until no particle is below the threshold. Returns 1 for
// rattlers. Used by FindContacts (geometric contacts) and by stiffness/ (force-bearing contacts).
// Throws Error if a pair index is >= n or min_contacts < 0.
std::vector<char> RecursiveRattlers(std::size_t n, const std::vector<std::pair<std::size_t, std::size_t>>& pairs,
                                    int min_contacts);

// Smallest relative gap over all pairs (gap / (R_i+R_j)); with the pair. +inf if no pair is
// within 1.5 max diameters.
struct GapReport {
  double min_relative_gap = 0.0;
  std::size_t i = 0, j = 0;
};
GapReport MinimumGap(const Packing& packing);

}  // namespace jampack
