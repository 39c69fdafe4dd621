#pragma once
// Cell list for neighbour searches in a periodic cell of any shape (cells in fractional
// coordinates, at least `cutoff` between opposite faces). Cells are at least `cutoff`
// wide, with at least 3 cells per direction when the box allows (else falls back to all pairs).
#include "jampack/core/box.h"
#include "jampack/core/types.h"

#include <functional>
#include <vector>

namespace jampack {

class CellList {
 public:
  CellList(const Box& box, const std::vector<Vec3>& position, double cutoff);
  // Calls f(i, j, d) once for every pair i < j with |d| < cutoff, d = minimum image of x_j - x_i.
  void ForEachPair(const std::function<void(std::size_t, std::size_t, const Vec3&)>& f) const;

 private:
  const Box& box_;
  const std::vector<Vec3>& pos_;
  double cutoff_;
  int nc_[3] = {1, 1, 1};
  bool all_pairs_ = false;
  std::vector<int> head_, next_;
};

}  // namespace jampack
