#include "jampack/neighbor/verlet_list.h"

#include "jampack/core/cell_list.h"
#include "jampack/core/error.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace jampack {

VerletList::VerletList(double skin) : skin_(skin) {
  if (!std::isfinite(skin) || !(skin >= 0.0)) {
    std::ostringstream s;
    s << "verlet list: skin must be finite and >= 0 (got " << skin << ")";
    throw Error(s.str());
  }
}

void VerletList::Build(const Packing& packing) {
  std::string why;
  if (!packing.IsValid(&why)) throw Error("verlet list: " + why);
  const double cutoff = 2.0 * packing.MaxRadius() + skin_;
  const Vec3 L = packing.box.PerpendicularWidths();
  if (!(cutoff < 0.5 * L.minCoeff()) && !(packing.box.IsOrthorhombic() && cutoff <= 0.5 * L.minCoeff())) {
    std::ostringstream s;
    s << "verlet list: search radius 2*R_max + skin = " << cutoff
      << " exceeds half the shortest box " << (packing.box.IsOrthorhombic() ? "length " : "width ")
      << 0.5 * L.minCoeff() << " (box too small" << (packing.box.IsOrthorhombic() ? "" : " or too tilted") << ")";
    throw Error(s.str());
  }

  box_ = packing.box;
  reference_ = packing.position;
  radius_ = packing.radius;
  max_radius_ = packing.MaxRadius();
  pairs_.clear();
  const std::vector<double>& R = radius_;
  CellList cells(box_, reference_, cutoff);
  cells.ForEachPair([&](std::size_t i, std::size_t j, const Vec3& d) {
    const double rc = R[i] + R[j] + skin_;
    if (d.squaredNorm() < rc * rc) pairs_.push_back({i, j});
  });
  std::sort(pairs_.begin(), pairs_.end(), [](const NeighborPair& a, const NeighborPair& b) {
    return a.i != b.i ? a.i < b.i : a.j < b.j;
  });
  built_ = true;
  ++build_count_;
}

bool VerletList::NeedsRebuild(const Packing& packing) const {
  if (!built_) return true;
  const std::size_t n = packing.size();
  if (n != reference_.size() || packing.position.size() != n) return true;
  if (packing.box.h() != box_.h()) return true;
  if (packing.radius != radius_) return true;
  const double limit2 = 0.25 * skin_ * skin_;  // (skin/2)^2
  // Orthorhombic minimum image by comparison with L/2 (the value of Box::MinimumImage except
  // within rounding of |d| = L/2, where either image is far beyond skin/2); Box::MinimumImage
  // for displacements beyond 1.5 L.
  const Vec3 L = box_.Lengths();
  const Vec3 half = 0.5 * L;
  const bool ortho = box_.IsOrthorhombic();
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 d = packing.position[i] - reference_[i];
    bool fast = ortho;
    for (int k = 0; k < 3; ++k) {
      if (d[k] > half[k]) d[k] -= L[k];
      else if (d[k] < -half[k]) d[k] += L[k];
      if (std::fabs(d[k]) > half[k]) fast = false;
    }
    if (!fast) d = box_.MinimumImage(packing.position[i] - reference_[i]);
    if (d.squaredNorm() > limit2) return true;
  }
  return false;
}

bool VerletList::NeedsRebuildAffine(const Packing& packing) const {
  if (!built_) return true;
  if (packing.box.h() == box_.h()) return NeedsRebuild(packing);
  const std::size_t n = packing.size();
  if (n != reference_.size() || packing.position.size() != n) return true;
  if (!packing.box.IsOrthorhombic()) return true;
  if (packing.radius != radius_) return true;
  const Vec3 L = packing.box.Lengths();
  if (2.0 * max_radius_ + skin_ > 0.5 * L.minCoeff()) return true;
  const Vec3 lambda = L.cwiseQuotient(box_.Lengths());
  const double lmin = lambda.minCoeff();
  // Allowed max |u| (a relative margin of 1e-9 for the rounding of the terms).
  double umax = lmin >= 1.0 ? 0.5 * skin_ : 0.5 * (lmin * skin_ - (1.0 - lmin) * 2.0 * max_radius_);
  umax *= 1.0 - 1e-9;
  if (!(umax > 0.0)) return true;
  const double limit2 = umax * umax;
  const Vec3 half = 0.5 * L;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 u0 = packing.position[i] - reference_[i].cwiseProduct(lambda);
    Vec3 d = u0;
    bool fast = true;
    for (int k = 0; k < 3; ++k) {
      if (d[k] > half[k]) d[k] -= L[k];
      else if (d[k] < -half[k]) d[k] += L[k];
      if (std::fabs(d[k]) > half[k]) fast = false;
    }
    if (!fast) d = packing.box.MinimumImage(u0);
    if (d.squaredNorm() > limit2) return true;
  }
  return false;
}

bool VerletList::Update(const Packing& packing) {
  if (!NeedsRebuild(packing)) return false;
  Build(packing);
  return true;
}

}  // namespace jampack
