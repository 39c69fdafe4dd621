#pragma once
// The Mindlin tangential kernels (physics.md §1): small stateless expressions on the stored
// tangential force h [N] of one contact, called by the DEM's pair loop (src/dem/dem.cpp) and by
// the frictional quasi-static stage (soft/frictional.h), so both update a spring with the same
// operations in the same order (same bits). The history variant is LAMMPS's `mindlin/force`:
// the stored quantity is the elastic tangential force, incremented by -k_t(delta) du_t with the
// current Mindlin stiffness k_t = 8 G* a (kernels.h MindlinStiffness), and capped at mu F_n.
// Convention (as the DEM): n is the unit normal from j to i, h is the force on i, the relative
// tangential displacement du_t is that of i's contact point against j's.
#include "jampack/core/types.h"

#include <cmath>

namespace jampack::kernel {

// The stored force h rotated into the tangent plane of the current normal n: its normal
// component removed and its magnitude kept (LAMMPS's frame update). Skipped (h unchanged) when
// |h.n| <= skip_below, e.g. kFrameEpsilon * mu F_n, so a spring already in the plane keeps its bits.
inline void RotateIntoTangentPlane(Vec3& h, const Vec3& n, double skip_below) {
  const double rsht = h.dot(n);
  if (std::fabs(rsht) > skip_below) {
    const double mag2 = h.squaredNorm();
    h -= rsht * n;
    const double prj2 = h.squaredNorm();
    h *= prj2 > 0.0 ? std::sqrt(mag2 / prj2) : 0.0;  // |h| kept
  }
}

// The tangential component of a relative displacement (or velocity) du of i's contact point
// against j's: du - (du.n) n - (R_i theta_i + R_j theta_j) x n, with wr = R_i theta_i + R_j theta_j
// (rotation increments [rad], or R_i w_i + R_j w_j for velocities).
inline Vec3 TangentialPart(const Vec3& du, const Vec3& n, const Vec3& wr) {
  const double un = du.dot(n);
  return du - un * n - wr.cross(n);
}

// Coulomb's cap on the total tangential force ft = h - ct vt (spring plus tangential damping
// ct vt; ct = 0 quasi-statically) at fcrit = mu |F_n|: when |ft| > fcrit the contact slides, ft
// is scaled to the cap and the spring set so that its force plus the damping equals it,
// h = ft + ct vt (return mapping; a spring of zero length carries no force, ft = 0). Returns
// true when sliding. (The squared test first: no sqrt for the clearly sticking contacts.)
inline bool CoulombCap(Vec3& ft, Vec3& h, double ct, const Vec3& vt, double fcrit) {
  const double fs2 = ft.squaredNorm();
  if (fs2 > (1.0 - 1e-12) * (fcrit * fcrit)) {
    const double fs = std::sqrt(fs2);
    if (fs > fcrit) {
      if (h.squaredNorm() != 0.0) {
        ft *= fcrit / fs;
        h = ft + ct * vt;
      } else {
        ft.setZero();
      }
      return true;
    }
  }
  return false;
}

}  // namespace jampack::kernel
