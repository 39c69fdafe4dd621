#pragma once
// Periodic simulation cell. The cell is the parallelepiped spanned by the columns of h
// (h = diag(Lx, Ly, Lz) for an orthorhombic box). Lengths are in whatever unit the owner uses:
// metres (SI) in a Packing handed across the library interface, reduced units inside a stage.
// Triclinic cells use LAMMPS's convention: h upper triangular, a = (lx, 0, 0), b = (xy, ly, 0),
// c = (xz, yz, lz) (Triclinic(), IsUpperTriangular()). The soft stage, the contact analysis and
// the stiffness matrix take any such cell; the hard-sphere stage and the DEM are orthorhombic.
#include "jampack/core/types.h"

#include <string>

namespace jampack {

class Box {
 public:
  Box() : h_(Mat3::Identity()), h_inv_(Mat3::Identity()) {}
  static Box Cubic(double L);
  static Box Orthorhombic(double Lx, double Ly, double Lz);
  static Box FromMatrix(const Mat3& h);  // columns are the cell vectors
  // LAMMPS's triclinic cell: edge lengths lx, ly, lz > 0 and tilts xy, xz, yz (same unit).
  static Box Triclinic(double lx, double ly, double lz, double xy, double xz, double yz);

  const Mat3& h() const { return h_; }
  const Mat3& h_inv() const { return h_inv_; }
  double Volume() const { return h_.determinant(); }
  bool IsOrthorhombic() const;
  bool IsUpperTriangular() const { return h_(1, 0) == 0.0 && h_(2, 0) == 0.0 && h_(2, 1) == 0.0; }
  Vec3 Lengths() const { return h_.colwise().norm(); }
  // Distances between opposite faces: w_k = V / |a_i x a_j| = 1 / |row k of h^-1| (the lengths
  // for an orthorhombic box). A cutoff below half the smallest one sees at most one image of a pair.
  Vec3 PerpendicularWidths() const {
    if (IsOrthorhombic()) return h_.diagonal();
    return h_inv_.rowwise().norm().cwiseInverse();
  }

  // Shortest periodic image of a separation vector: fractional components rounded into
  // [-1/2, 1/2] (exact for orthorhombic boxes, and in any cell when the result is shorter than
  // half the smallest perpendicular width), else the shortest of that image's 27 neighbours.
  Vec3 MinimumImage(const Vec3& d) const;
  // Map a position into the primary cell [0, L).
  Vec3 Wrap(const Vec3& x) const;
  // Fractional coordinates s = h^-1 x.
  Vec3 ToFractional(const Vec3& x) const { return h_inv_ * x; }
  Vec3 FromFractional(const Vec3& s) const { return h_ * s; }
  // Scale the box (and nothing else) by a factor in every direction.
  Box Scaled(double factor) const { return FromMatrix(h_ * factor); }

  // Empty if valid, else a one-line reason.
  bool IsValid(std::string* why) const;

 private:
  Mat3 h_, h_inv_;
  double half_width2_ = 0.25;  // (half the smallest perpendicular width)^2, for MinimumImage
};

}  // namespace jampack
