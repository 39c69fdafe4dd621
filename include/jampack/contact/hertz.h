#pragma once
// Normal contact laws of one pair, as small header-only evaluators (in the style of HOOMD-blue's
// EvaluatorPairLJ): build one from the pair's parameters, then ask it about a total overlap.
//
// Convention (used everywhere in jampack): delta = R_i + R_j - r is the TOTAL normal overlap [m];
// delta <= 0 means no contact (everything zero). The force magnitude F = dU/d(delta) >= 0 is
// repulsive; the normal stiffness k = dF/d(delta) = d^2U/dr^2 (so dF/dr = -k).
// Units: SI when the parameters are SI (E* in Pa, lengths in m -> F in N, U in J, k in N/m).
#include "jampack/contact/kernels.h"
#include "jampack/core/types.h"

#include <cmath>

namespace jampack {

// What a normal evaluator returns for one overlap.
struct NormalResponse {
  double energy = 0.0;     // U(delta) [J]
  double force = 0.0;      // F = dU/d(delta) [N], repulsive magnitude
  double stiffness = 0.0;  // k = dF/d(delta) [N/m]
};

// Hertz normal contact with the Mindlin no-slip tangential stiffness.
//   a = sqrt(R* delta)             contact radius [m]
//   U = (8/15) E* sqrt(R*) delta^(5/2)
//   F = (4/3)  E* sqrt(R*) delta^(3/2)
//   k_n = dF/d(delta) = 2 E* a,    k_t = 8 G* a   (tangential stiffness, Mindlin)
class HertzEvaluator {
 public:
  // e_star = E* [Pa], r_star = R* [m], g_star = G* [Pa] (only needed for k_t).
  HertzEvaluator(double e_star, double r_star, double g_star = 0.0)
      : e_star_(e_star), g_star_(g_star), r_star_(r_star), sqrt_r_star_(std::sqrt(r_star)) {}

  double ContactRadius(double delta) const { return delta > 0.0 ? std::sqrt(r_star_ * delta) : 0.0; }
  double Energy(double delta) const {
    return delta > 0.0 ? (8.0 / 15.0) * e_star_ * sqrt_r_star_ * delta * delta * std::sqrt(delta) : 0.0;
  }
  double Force(double delta) const {
    return delta > 0.0 ? (4.0 / 3.0) * e_star_ * sqrt_r_star_ * delta * std::sqrt(delta) : 0.0;
  }
  double NormalStiffness(double delta) const { return 2.0 * e_star_ * ContactRadius(delta); }
  double TangentialStiffness(double delta) const { return 8.0 * g_star_ * ContactRadius(delta); }

  // Energy, force and normal stiffness at once; false (and zeros) when delta <= 0.
  bool Evaluate(double delta, NormalResponse* out) const {
    *out = NormalResponse{};
    if (!(delta > 0.0)) return false;
    // The shared kernels (contact/kernels.h): the DEM and the soft force loop give the same bits.
    const kernel::HertzPairConstants k = kernel::MakeHertzConstants(e_star_, sqrt_r_star_);
    const double sd = std::sqrt(delta);
    out->energy = kernel::HertzEnergy(k.c815, delta, sd);
    out->force = kernel::HertzForce(k.c43, delta, sd);
    out->stiffness = kernel::HertzStiffness(k.c2, sd);  // = 2 E* sqrt(R* delta)
    return true;
  }

 private:
  double e_star_, g_star_, r_star_, sqrt_r_star_;
};

// O'Hern et al. soft-sphere potential V = (epsilon/alpha) (1 - r/sigma)^alpha for r < sigma,
// with sigma = R_i + R_j. alpha = 2: harmonic; alpha = 5/2: Hertz-like. Written in the overlap
// delta = sigma - r:
//   U = (epsilon/alpha) (delta/sigma)^alpha
//   F = dU/d(delta) = (epsilon/sigma) (delta/sigma)^(alpha-1)
//   k = dF/d(delta) = (alpha-1) (epsilon/sigma^2) (delta/sigma)^(alpha-2)   (= -dF/dr)
// epsilon [J], sigma [m]; alpha > 1 (alpha = 2 gives the constant stiffness epsilon/sigma^2).
class HarmonicEvaluator {
 public:
  HarmonicEvaluator(double epsilon, double sigma, double alpha = 2.0)
      : epsilon_(epsilon), sigma_(sigma), alpha_(alpha) {}

  double Overlap(double r) const { return sigma_ - r; }
  bool Evaluate(double delta, NormalResponse* out) const {
    *out = NormalResponse{};
    if (!(delta > 0.0)) return false;
    const double x = delta / sigma_;  // dimensionless overlap
    const double xa2 = kernel::HarmonicXa2(x, alpha_);  // x^(alpha-2)
    out->energy = kernel::HarmonicEnergy(epsilon_ / alpha_, xa2, x);
    out->force = kernel::HarmonicForce(epsilon_ / sigma_, xa2, x);
    out->stiffness = kernel::HarmonicStiffness((alpha_ - 1.0) * epsilon_ / (sigma_ * sigma_), xa2);
    return true;
  }
  double Energy(double delta) const { NormalResponse o; Evaluate(delta, &o); return o.energy; }
  double Force(double delta) const { NormalResponse o; Evaluate(delta, &o); return o.force; }
  double NormalStiffness(double delta) const { NormalResponse o; Evaluate(delta, &o); return o.stiffness; }

 private:
  double epsilon_, sigma_, alpha_;
};

// 3x3 stiffness block of one frictionless central-force pair.
//   n = (x_j - x_i)/r (unit vector from i to j), r = |x_j - x_i| [m],
//   force = F >= 0 repulsive magnitude [N], stiffness = k = dF/d(delta) [N/m].
// With U(r) the pair energy, dU/dr = -F and d^2U/dr^2 = k, so
//   K = d^2U / dx_i dx_i = k n n^T - (F/r) (I - n n^T)            [N/m]
// (the transverse term is NEGATIVE for a repulsive, compressed contact: the pre-stress term).
// d^2U/dx_j dx_j = K and the off-diagonal blocks d^2U/dx_i dx_j = d^2U/dx_j dx_i = -K.
inline Mat3 PairStiffnessBlock(const Vec3& n, double r, double force, double stiffness) {
  const Mat3 nn = n * n.transpose();
  return stiffness * nn - (force / r) * (Mat3::Identity() - nn);
}

// Makse et al. form of the Hertz force between two identical spheres, used only to check the
// conventions: F = (2/3) k_n R^(1/2) w^(3/2), k_n = 4G/(1-nu), R = grain radius [m], w = delta/2 the
// half overlap [m]. Equals HertzEvaluator(E*, R/2).Force(2w). Note: their tangential
// k_t (R w)^(1/2) with k_t = 8G/(2-nu) is exactly twice the Mindlin 8 G* a at the same contact,
// so it agrees with ours only when applied to the half shear displacement (s = u_t/2).
inline double MakseNormalForce(double shear_modulus, double poisson, double radius, double half_overlap) {
  if (!(half_overlap > 0.0)) return 0.0;
  const double kn = 4.0 * shear_modulus / (1.0 - poisson);
  return (2.0 / 3.0) * kn * std::sqrt(radius) * half_overlap * std::sqrt(half_overlap);
}

}  // namespace jampack
