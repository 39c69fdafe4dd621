#include "jampack/core/cell_list.h"

#include "jampack/core/error.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace jampack {

CellList::CellList(const Box& box, const std::vector<Vec3>& position, double cutoff)
    : box_(box), pos_(position), cutoff_(cutoff) {
  if (!(cutoff > 0.0)) throw Error("cell list: cutoff must be > 0");  // also rejects NaN
  // Cells in fractional coordinates, at least `cutoff` wide between opposite faces: every pair
  // closer than the cutoff is then in neighbouring cells, in any cell shape.
  // (A cutoff beyond half the smallest width: all pairs, each with its shortest image.)
  const Vec3 L = box.PerpendicularWidths();
  if (!box.IsOrthorhombic() && !(cutoff < 0.5 * L.minCoeff())) all_pairs_ = true;
  // Cells at least `cutoff` wide, computed in double (L/cutoff may exceed INT_MAX). In a sparse
  // box cap the total at ~2 cells per particle: wider cells stay correct and the list stays O(N).
  if (all_pairs_) return;
  double want[3], total = 1.0;
  for (int k = 0; k < 3; ++k) {
    want[k] = std::max(1.0, std::floor(L[k] / cutoff));
    if (want[k] < 3.0) all_pairs_ = true;
    total *= want[k];
  }
  if (all_pairs_) return;
  const double max_cells = std::max(27.0, 2.0 * static_cast<double>(pos_.size()));
  if (total > max_cells) {
    // Share the budget out, narrowest direction first, never below 3 cells per direction.
    int order[3] = {0, 1, 2};
    std::sort(order, order + 3, [&](int a, int b) { return want[a] < want[b]; });
    double budget = max_cells;
    for (int t = 0; t < 3; ++t) {
      const int k = order[t];
      want[k] = std::min(want[k], std::max(3.0, std::floor(std::pow(budget, 1.0 / (3 - t)) * (1 + 1e-12))));
      budget /= want[k];
    }
  }
  for (int k = 0; k < 3; ++k) nc_[k] = static_cast<int>(want[k]);
  const int ncell = nc_[0] * nc_[1] * nc_[2];
  head_.assign(ncell, -1);
  next_.assign(pos_.size(), -1);
  for (std::size_t i = 0; i < pos_.size(); ++i) {
    const Vec3 s = box.ToFractional(box.Wrap(pos_[i]));
    int c[3];
    for (int k = 0; k < 3; ++k) c[k] = std::min(nc_[k] - 1, static_cast<int>(s[k] * nc_[k]));
    const int id = (c[2] * nc_[1] + c[1]) * nc_[0] + c[0];
    next_[i] = head_[id];
    head_[id] = static_cast<int>(i);
  }
}

void CellList::ForEachPair(const std::function<void(std::size_t, std::size_t, const Vec3&)>& f) const {
  const double rc2 = cutoff_ * cutoff_;
  if (all_pairs_) {
    for (std::size_t i = 0; i < pos_.size(); ++i)
      for (std::size_t j = i + 1; j < pos_.size(); ++j) {
        const Vec3 d = box_.MinimumImage(pos_[j] - pos_[i]);
        if (d.squaredNorm() < rc2) f(i, j, d);
      }
    return;
  }
  for (int cz = 0; cz < nc_[2]; ++cz)
    for (int cy = 0; cy < nc_[1]; ++cy)
      for (int cx = 0; cx < nc_[0]; ++cx) {
        const int id = (cz * nc_[1] + cy) * nc_[0] + cx;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int nx = (cx + dx + nc_[0]) % nc_[0], ny = (cy + dy + nc_[1]) % nc_[1],
                        nz = (cz + dz + nc_[2]) % nc_[2];
              const int nid = (nz * nc_[1] + ny) * nc_[0] + nx;
              if (nid < id) continue;  // each cell pair once
              for (int i = head_[id]; i >= 0; i = next_[i])
                for (int j = head_[nid]; j >= 0; j = next_[j]) {
                  if (nid == id && j <= i) continue;
                  const Vec3 d = box_.MinimumImage(pos_[j] - pos_[i]);
                  if (d.squaredNorm() < rc2) {
                    if (i < j) f(i, j, d);
                    else f(j, i, -d);
                  }
                }
            }
      }
}

}  // namespace jampack
