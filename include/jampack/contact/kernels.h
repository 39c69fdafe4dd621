#pragma once
// The contact-law kernels: small stateless expressions that every pair loop calls (the DEM's
// scalar and SSE2 loops, the quasi-static force loop, HertzEvaluator and so the stiffness
// matrix). One expression, one rounding sequence: a pair evaluated by any of them gives the same
// bits (tests/unit/test_kernels.cpp).
//
// Templated on the scalar type T: double, or a GCC/Clang vector type such as SSE2's __m128d
// (whose * and + are the element-wise IEEE operations, so the packed result equals the scalar
// one lane by lane).
//
// Hertz (physics.md §1), per pair with E* [Pa], R* [m], delta the total overlap [m], sd = sqrt(delta):
//   c    = E* sqrt(R*)               [N/m^(3/2)]
//   F    = (4/3) c delta sqrt(delta)   [N]     = c43 * delta * sd
//   U    = (8/15) c delta^2 sqrt(delta) [J]    = c815 * delta * delta * sd
//   k_n  = 2 c sqrt(delta)           [N/m]     = c2 * sd
//   a    = sqrt(R*) sqrt(delta)      [m]       contact radius
// The prefactors are rounded once per pair (HertzPairConstants) and the kernels multiply left to
// right, so HertzEvaluator::Evaluate, the DEM and the soft force loop agree to the bit.
#include <cmath>

namespace jampack::kernel {

struct HertzPairConstants {
  double srstar = 0.0;  // sqrt(R*) [m^(1/2)]
  double c43 = 0.0;     // (4/3) E* sqrt(R*)
  double c815 = 0.0;    // (8/15) E* sqrt(R*)
  double c2 = 0.0;      // 2 E* sqrt(R*)
};

// e_star = E* [Pa]; srstar = sqrt(R*) [m^(1/2)].
inline HertzPairConstants MakeHertzConstants(double e_star, double srstar) {
  HertzPairConstants k;
  k.srstar = srstar;
  const double c = e_star * srstar;
  k.c43 = (4.0 / 3.0) * c;
  k.c815 = (8.0 / 15.0) * c;
  k.c2 = 2.0 * c;
  return k;
}

template <class T> inline T HertzForce(T c43, T delta, T sd) { return c43 * delta * sd; }
template <class T> inline T HertzEnergy(T c815, T delta, T sd) { return c815 * delta * delta * sd; }
template <class T> inline T HertzStiffness(T c2, T sd) { return c2 * sd; }
template <class T> inline T HertzContactRadius(T srstar, T sd) { return srstar * sd; }
// Mindlin no-slip tangential stiffness k_t = 8 G* a [N/m]; kt_pre = 8 G*.
template <class T> inline T MindlinStiffness(T kt_pre, T a) { return kt_pre * a; }

// O'Hern harmonic-family law V = (epsilon/alpha)(delta/sigma)^alpha, per pair with sigma = R_i + R_j:
//   x = delta / sigma, xa2 = x^(alpha-2) (1 for alpha = 2)
//   U = (epsilon/alpha) xa2 x^2,  F = (epsilon/sigma) xa2 x,  k = (alpha-1)(epsilon/sigma^2) xa2.
struct HarmonicPairConstants {
  double inv_sigma = 0.0;  // 1/sigma [1/m]
  double ce = 0.0;         // epsilon / alpha [J]
  double cf = 0.0;         // epsilon / sigma [N]
  double ck = 0.0;         // (alpha - 1) epsilon / sigma^2 [N/m]
};
inline HarmonicPairConstants MakeHarmonicConstants(double epsilon, double sigma, double alpha) {
  HarmonicPairConstants k;
  k.inv_sigma = 1.0 / sigma;
  k.ce = epsilon / alpha;
  k.cf = epsilon / sigma;
  k.ck = (alpha - 1.0) * epsilon / (sigma * sigma);
  return k;
}
// xa2 = x^(alpha - 2): 1 when alpha == 2 (the common case, no pow).
inline double HarmonicXa2(double x, double alpha) { return alpha == 2.0 ? 1.0 : std::pow(x, alpha - 2.0); }
template <class T> inline T HarmonicEnergy(T ce, T xa2, T x) { return ce * xa2 * x * x; }
template <class T> inline T HarmonicForce(T cf, T xa2, T x) { return cf * xa2 * x; }
template <class T> inline T HarmonicStiffness(T ck, T xa2) { return ck * xa2; }

}  // namespace jampack::kernel
