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

// The frame-update threshold of RotateIntoTangentPlane, relative to the Coulomb cap mu F_n
// (LAMMPS pair granular's EPSILON), used by the DEM and the quasi-static frictional stage alike.
constexpr double kFrameEpsilon = 1e-10;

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

// The 3x3 cross-product matrix [v]x (v x w = [v]x w).
inline Mat3 CrossMatrix(const Vec3& v) {
  Mat3 m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// The linearised law of one contact at a committed configuration (du = 0), at fixed history: the
// blocks of the frictional stiffness matrix (stiffness/frictional_stiffness.h; derivation in
// docs/frictional.md). Generalised coordinates per grain: its translation x and R theta (theta its
// rotation increment); generalised forces: F and T / R. With dd = dx_i - dx_j and
// dw = R_i dtheta_i + R_j dtheta_j the changes of the force on i, f = F_n n + F_t, and of the
// generalised torque on i (and on j, equal), tau = -n x F_t, are
//   df = -a dd - b dw,    dtau = -c dd - d dw,
// with P = I - n n^T, F_t the tangential force (on i), and
//   g = (1/r) n F_t^T + k_t Q + [sliding] mu k_n s n^T     (the tangential part: dF_t = -g dd - k_t Q [n]x dw)
//   a = k_n n n^T - (F_n / r) P + g,   b = k_t Q [n]x,   c = -(1/r) [F_t]x P - [n]x g,   d = -k_t [n]x Q [n]x.
// Q = P for a sticking contact. A sliding contact (|F_t| at mu F_n) takes the return mapping's
// consistent tangent on the loading branch: no tangential stiffness along its slip direction
// s = F_t / |F_t| (Q = P - s s^T) and a tangential force that follows the cap, mu dF_n s. A
// contact with no cap (mu F_n = 0) carries no tangential force at all: g = 0, b = c = d = 0.
// The (1/r) terms are the geometric ones: the normal turning under the pre-stress F_n, and the
// stored spring turned into the new tangent plane (RotateIntoTangentPlane keeps |h|).
struct ContactTangent {
  Mat3 a, b, c, d;  // [N/m]
};
inline ContactTangent LinearisedContact(const Vec3& n, double r, double fn, double kn, double kt, const Vec3& ft,
                                        double mu, bool sliding) {
  const Mat3 nn = n * n.transpose();
  const Mat3 p = Mat3::Identity() - nn;
  ContactTangent t;
  t.a = kn * nn - (fn / r) * p;
  t.b.setZero();
  t.c.setZero();
  t.d.setZero();
  if (!(mu * fn > 0.0)) return t;
  Mat3 q = p;
  Mat3 g = (1.0 / r) * n * ft.transpose();
  const double fs = ft.norm();
  if (sliding && fs > 0.0) {
    const Vec3 s = ft / fs;
    q -= s * s.transpose();
    g += (mu * kn) * s * n.transpose();
  }
  g += kt * q;
  const Mat3 nx = CrossMatrix(n);
  t.a += g;
  t.b = kt * q * nx;
  t.c = -(1.0 / r) * CrossMatrix(ft) * p - nx * g;
  t.d = -kt * nx * q * nx;
  return t;
}

}  // namespace jampack::kernel
