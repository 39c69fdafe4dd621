#include "jampack/core/box.h"

#include "jampack/core/error.h"

#include <cmath>
#include <sstream>

namespace jampack {

Box Box::Cubic(double L) { return Orthorhombic(L, L, L); }

Box Box::Orthorhombic(double Lx, double Ly, double Lz) {
  Mat3 h = Mat3::Zero();
  h(0, 0) = Lx;
  h(1, 1) = Ly;
  h(2, 2) = Lz;
  return FromMatrix(h);
}

Box Box::Triclinic(double lx, double ly, double lz, double xy, double xz, double yz) {
  Mat3 h;
  h << lx, xy, xz,  //
      0.0, ly, yz,  //
      0.0, 0.0, lz;
  return FromMatrix(h);
}

Box Box::FromMatrix(const Mat3& h) {
  Box b;
  b.h_ = h;
  b.h_inv_ = h.inverse();
  const double w = 0.5 * b.PerpendicularWidths().minCoeff();
  b.half_width2_ = w * w;
  return b;
}

bool Box::IsOrthorhombic() const {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      if (r != c && h_(r, c) != 0.0) return false;
  return true;
}

Vec3 Box::MinimumImage(const Vec3& d) const {
  if (IsOrthorhombic()) {
    Vec3 out;
    for (int k = 0; k < 3; ++k) {
      const double L = h_(k, k);
      out[k] = d[k] - L * std::nearbyint(d[k] / L);
    }
    return out;
  }
  Vec3 s = h_inv_ * d;
  for (int k = 0; k < 3; ++k) s[k] -= std::nearbyint(s[k]);
  // The rounded image is the shortest when it is shorter than half the smallest width; else
  // (small or strongly tilted cells) the shortest is among its 26 neighbours.
  Vec3 best = h_ * s;
  if (best.squaredNorm() < half_width2_) return best;
  for (int a = -1; a <= 1; ++a)
    for (int b = -1; b <= 1; ++b)
      for (int c = -1; c <= 1; ++c) {
        const Vec3 t = h_ * (s + Vec3(a, b, c));
        if (t.squaredNorm() < best.squaredNorm()) best = t;
      }
  return best;
}

Vec3 Box::Wrap(const Vec3& x) const {
  Vec3 s = h_inv_ * x;
  for (int k = 0; k < 3; ++k) {
    s[k] -= std::floor(s[k]);
    if (s[k] >= 1.0) s[k] = 0.0;  // guard -tiny -> 1.0 after floor
  }
  if (IsOrthorhombic()) return Vec3(s[0] * h_(0, 0), s[1] * h_(1, 1), s[2] * h_(2, 2));
  return h_ * s;
}

bool Box::IsValid(std::string* why) const {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(h_(r, c))) {
        if (why) *why = "box matrix has a non-finite entry";
        return false;
      }
  const double v = h_.determinant();
  if (!(v > 0.0)) {
    if (why) {
      std::ostringstream s;
      s << "box volume must be positive (got " << v << ")";
      *why = s.str();
    }
    return false;
  }
  return true;
}

}  // namespace jampack
