#pragma once
// Verlet neighbour list with a skin, built on top of CellList (any periodic cell).
//
// Build() stores every pair i < j with |d_ij| < R_i + R_j + skin (d_ij = minimum image of
// x_j - x_i), together with the reference positions, radii and box. The list stays complete
// for contacts (|d_ij| < R_i + R_j) as long as no particle has moved more than skin/2 since the
// build and neither the box nor the radii changed; NeedsRebuild() checks exactly that.
// A box change of any kind (affine strain, compression) forces a rebuild.
// Lengths in metres (or any one unit, consistently). The pair separations are NOT stored:
// users recompute the minimum image of x_j - x_i from the current positions.
#include "jampack/core/box.h"
#include "jampack/core/packing.h"
#include "jampack/core/types.h"

#include <cstddef>
#include <vector>

namespace jampack {

struct NeighborPair {
  std::size_t i = 0, j = 0;  // i < j
};

class VerletList {
 public:
  VerletList() = default;
  // skin [m] >= 0: extra distance beyond contact kept in the list.
  explicit VerletList(double skin);

  // Rebuild from scratch. Throws Error if the packing or box is invalid, the box is not
  // orthorhombic, or the search radius 2 R_max + skin exceeds half the shortest box length
  // (then a pair could interact through more than one periodic image).
  void Build(const Packing& packing);
  // True if the list may be incomplete for `packing`: never built, particle count or radii
  // changed, box changed, or some particle moved more than skin/2 (minimum-image displacement,
  // so re-wrapping a particle into the box does not count as moving).
  bool NeedsRebuild(const Packing& packing) const;
  // The same, except that an affine change of the (orthorhombic) box is allowed: with
  // lambda_a = L_a / L_a,build the box stretch, each particle's displacement is measured from its
  // affinely mapped reference position, u_i = x_i - lambda x_i,build (minimum image), and the
  // list is complete for contacts as long as
  //   2 max|u_i| <= skin                                            (min lambda >= 1)
  //   2 max|u_i| <= min(lambda) skin - (1 - min(lambda)) 2 R_max   (min lambda < 1)
  // (any pair not listed had |d| >= R_i + R_j + skin at the build, so now
  // |d| >= min(lambda) (R_i + R_j + skin) - 2 max|u| >= R_i + R_j). True also if the box is no
  // longer orthorhombic or has become too short for the search radius (Build then throws).
  // For an unchanged box this is NeedsRebuild.
  bool NeedsRebuildAffine(const Packing& packing) const;
  // Rebuild if needed; returns true if it rebuilt.
  bool Update(const Packing& packing);

  const std::vector<NeighborPair>& pairs() const { return pairs_; }
  std::size_t size() const { return pairs_.size(); }
  double skin() const { return skin_; }
  bool built() const { return built_; }
  std::size_t build_count() const { return build_count_; }  // number of Build() calls
  const Box& reference_box() const { return box_; }

 private:
  double skin_ = 0.0;
  bool built_ = false;
  std::size_t build_count_ = 0;
  Box box_;
  std::vector<Vec3> reference_;   // positions at the last build [m]
  std::vector<double> radius_;    // radii at the last build [m]
  double max_radius_ = 0.0;       // their maximum [m]
  std::vector<NeighborPair> pairs_;  // sorted by (i, j)
};

}  // namespace jampack
