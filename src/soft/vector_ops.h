// Packed (SSE2) vector loops of the minimisers: src/soft/minimizer.cpp (our L-BFGS and FIRE)
// and src/soft/frictional.cpp (the frictional stage's L-BFGS). Each element gets the operations
// of the plain loop, and the dot products keep four partial sums in fixed lanes, so the results
// do not depend on the compiler's vectorisation. Internal to the library.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace jampack::vec {

// Dot and AxpyDot also come in AVX2 form (src/soft/vector_ops.cpp), used when the CPU has AVX2:
// the four partial sums are the four lanes of one 256-bit register, each element gets the same
// multiply and add (no FMA), so the results are the same bits as the SSE2 and scalar forms.
namespace detail {
extern bool wide;  // set at start-up from the CPU (AVX2)
double DotWide(const double* a, const double* b, std::size_t m);
double AxpyDotWide(double* d, const double* x, double c, const double* w, std::size_t m);
// The minimisers' element-wise loops (AddScaled, MaxAbs, MaxNorm2, FireMix, below), four
// doubles at a time: element by element the same operations, and maxima that do
// not depend on the order, so the same bits as the SSE2 and scalar loops.
void AddScaledWide(double* y, const double* x, double a, const double* d, std::size_t m);
double MaxAbsWide(const double* x, std::size_t m, double start);
double MaxNorm2Wide(const double* x, const double* y, const double* z, std::size_t n);
void FireMixWide(double* v, double* dx, const double* F, double b, double c, double dt, std::size_t m);
}  // namespace detail
// Selects the AVX2 forms (when the CPU has AVX2) or the SSE2 ones; returns the previous choice.
// For tests that compare the two.
bool SetWide(bool on);

// a.b with four independent partial sums (a fixed order: the same bits on every run; the
// chains of one accumulator would make the dot products latency-bound).
inline double Dot(const double* a, const double* b, std::size_t m) {
  if (detail::wide) return detail::DotWide(a, b, m);
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  std::size_t k = 0;
#if defined(__SSE2__)
  // The same four sums in two packed registers (lanes s0 s1 and s2 s3): the same bits.
  __m128d s01 = _mm_setzero_pd(), s23 = _mm_setzero_pd();
  for (; k + 4 <= m; k += 4) {
    s01 = _mm_add_pd(s01, _mm_mul_pd(_mm_loadu_pd(a + k), _mm_loadu_pd(b + k)));
    s23 = _mm_add_pd(s23, _mm_mul_pd(_mm_loadu_pd(a + k + 2), _mm_loadu_pd(b + k + 2)));
  }
  s0 = _mm_cvtsd_f64(s01), s1 = _mm_cvtsd_f64(_mm_unpackhi_pd(s01, s01));
  s2 = _mm_cvtsd_f64(s23), s3 = _mm_cvtsd_f64(_mm_unpackhi_pd(s23, s23));
#else
  for (; k + 4 <= m; k += 4) {
    s0 += a[k] * b[k];
    s1 += a[k + 1] * b[k + 1];
    s2 += a[k + 2] * b[k + 2];
    s3 += a[k + 3] * b[k + 3];
  }
#endif
  for (; k < m; ++k) s0 += a[k] * b[k];
  return (s0 + s1) + (s2 + s3);
}

// y = a x (y may be x).
inline void ScaleTo(double* y, double a, const double* x, std::size_t m) {
  std::size_t k = 0;
#if defined(__SSE2__)
  const __m128d aa = _mm_set1_pd(a);
  for (; k + 2 <= m; k += 2) _mm_storeu_pd(y + k, _mm_mul_pd(aa, _mm_loadu_pd(x + k)));
#endif
  for (; k < m; ++k) y[k] = a * x[k];
}

// d += c x, and returns w.d of the updated d (four partial sums, as Dot; w may be null: 0).
// One pass instead of two in the L-BFGS recursion. This and Dot are half of an L-BFGS
// evaluation at N = 10^4 (the memory is 2 x 10 vectors of 3N doubles), hence the packed code.
inline double AxpyDot(double* d, const double* x, double c, const double* w, std::size_t m) {
  if (detail::wide) return detail::AxpyDotWide(d, x, c, w, m);
  std::size_t k = 0;
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
#if defined(__SSE2__)
  const __m128d cc = _mm_set1_pd(c);
  if (!w) {
    for (; k + 2 <= m; k += 2)
      _mm_storeu_pd(d + k, _mm_add_pd(_mm_loadu_pd(d + k), _mm_mul_pd(cc, _mm_loadu_pd(x + k))));
    for (; k < m; ++k) d[k] += c * x[k];
    return 0.0;
  }
  __m128d s01 = _mm_setzero_pd(), s23 = _mm_setzero_pd();
  for (; k + 4 <= m; k += 4) {
    const __m128d d01 = _mm_add_pd(_mm_loadu_pd(d + k), _mm_mul_pd(cc, _mm_loadu_pd(x + k)));
    const __m128d d23 = _mm_add_pd(_mm_loadu_pd(d + k + 2), _mm_mul_pd(cc, _mm_loadu_pd(x + k + 2)));
    _mm_storeu_pd(d + k, d01);
    _mm_storeu_pd(d + k + 2, d23);
    s01 = _mm_add_pd(s01, _mm_mul_pd(_mm_loadu_pd(w + k), d01));
    s23 = _mm_add_pd(s23, _mm_mul_pd(_mm_loadu_pd(w + k + 2), d23));
  }
  s0 = _mm_cvtsd_f64(s01), s1 = _mm_cvtsd_f64(_mm_unpackhi_pd(s01, s01));
  s2 = _mm_cvtsd_f64(s23), s3 = _mm_cvtsd_f64(_mm_unpackhi_pd(s23, s23));
#else
  if (!w) {
    for (; k < m; ++k) d[k] += c * x[k];
    return 0.0;
  }
  for (; k + 4 <= m; k += 4) {
    d[k] += c * x[k];
    d[k + 1] += c * x[k + 1];
    d[k + 2] += c * x[k + 2];
    d[k + 3] += c * x[k + 3];
    s0 += w[k] * d[k];
    s1 += w[k + 1] * d[k + 1];
    s2 += w[k + 2] * d[k + 2];
    s3 += w[k + 3] * d[k + 3];
  }
#endif
  for (; k < m; ++k) {
    d[k] += c * x[k];
    s0 += w[k] * d[k];
  }
  return (s0 + s1) + (s2 + s3);
}

// The element-wise loops of the minimisers (src/soft/minimizer.cpp), packed two doubles at a
// time (four with AVX2: vector_ops.cpp, the same bits). Each element gets the same operations
// as in a scalar loop, and a maximum does not depend on the order, so the
// results are the same bits as the plain loops (which the compiler at -O2 leaves scalar).
// y = x + a d (y may be x).
inline void AddScaled(double* y, const double* x, double a, const double* d, std::size_t m) {
  if (detail::wide) return detail::AddScaledWide(y, x, a, d, m);
  std::size_t k = 0;
#if defined(__SSE2__)
  const __m128d aa = _mm_set1_pd(a);
  for (; k + 2 <= m; k += 2)
    _mm_storeu_pd(y + k, _mm_add_pd(_mm_loadu_pd(x + k), _mm_mul_pd(aa, _mm_loadu_pd(d + k))));
#endif
  for (; k < m; ++k) y[k] = x[k] + a * d[k];
}

// max(start, max_k |x_k|), with std::max's rule (a NaN element is passed over).
inline double MaxAbs(const double* x, std::size_t m, double start) {
  if (detail::wide) return detail::MaxAbsWide(x, m, start);
  std::size_t k = 0;
  double r = start;
#if defined(__SSE2__)
  const __m128d sign = _mm_set1_pd(-0.0);
  __m128d acc = _mm_set1_pd(start);
  for (; k + 2 <= m; k += 2) acc = _mm_max_pd(_mm_andnot_pd(sign, _mm_loadu_pd(x + k)), acc);
  r = std::max(_mm_cvtsd_f64(acc), _mm_cvtsd_f64(_mm_unpackhi_pd(acc, acc)));
#endif
  for (; k < m; ++k) r = std::max(r, std::fabs(x[k]));
  return r;
}

// max over k of x_k^2 + y_k^2 + z_k^2 (0 for n = 0; a NaN passed over as by std::max).
inline double MaxNorm2(const double* x, const double* y, const double* z, std::size_t n) {
  if (detail::wide) return detail::MaxNorm2Wide(x, y, z, n);
  std::size_t k = 0;
  double r = 0.0;
#if defined(__SSE2__)
  __m128d acc = _mm_setzero_pd();
  for (; k + 2 <= n; k += 2) {
    const __m128d a = _mm_loadu_pd(x + k), b = _mm_loadu_pd(y + k), c = _mm_loadu_pd(z + k);
    const __m128d v = _mm_add_pd(_mm_add_pd(_mm_mul_pd(a, a), _mm_mul_pd(b, b)), _mm_mul_pd(c, c));
    acc = _mm_max_pd(v, acc);
  }
  r = std::max(_mm_cvtsd_f64(acc), _mm_cvtsd_f64(_mm_unpackhi_pd(acc, acc)));
#endif
  for (; k < n; ++k) r = std::max(r, x[k] * x[k] + y[k] * y[k] + z[k] * z[k]);
  return r;
}

// FIRE's mixing: v = b v + c F, dx = dt v.
inline void FireMix(double* v, double* dx, const double* F, double b, double c, double dt, std::size_t m) {
  if (detail::wide) return detail::FireMixWide(v, dx, F, b, c, dt, m);
  std::size_t k = 0;
#if defined(__SSE2__)
  const __m128d bb = _mm_set1_pd(b), cc = _mm_set1_pd(c), tt = _mm_set1_pd(dt);
  for (; k + 2 <= m; k += 2) {
    const __m128d vv = _mm_add_pd(_mm_mul_pd(bb, _mm_loadu_pd(v + k)), _mm_mul_pd(cc, _mm_loadu_pd(F + k)));
    _mm_storeu_pd(v + k, vv);
    _mm_storeu_pd(dx + k, _mm_mul_pd(tt, vv));
  }
#endif
  for (; k < m; ++k) {
    v[k] = b * v[k] + c * F[k];
    dx[k] = dt * v[k];
  }
}

// The L-BFGS two-loop recursion: d <- H d, H the inverse-Hessian estimate from the `stored`
// newest pairs (s, y) of a ring of `mem` slots whose newest slot is `newest`. s(i) and y(i)
// give slot i's vectors (m doubles each), rho[i] = 1 / (s_i . y_i), a is scratch of mem
// doubles, and middle(d) applies the initial estimate H0 between the two loops (e.g. the
// scaling s.y / y.y). Each pass fuses the update of d with the next dot product (AxpyDot).
template <class SAt, class YAt, class Middle>
inline void TwoLoop(double* d, std::size_t m, int stored, int newest, int mem, const double* rho, double* a, SAt s,
                    YAt y, Middle middle) {
  auto slot = [&](int t) { return (newest - t + mem) % mem; };  // the t-th newest pair
  if (stored > 0) {
    double sd = Dot(s(slot(0)), d, m);
    for (int t = 0; t < stored; ++t) {
      const int i = slot(t);
      a[i] = rho[i] * sd;
      sd = AxpyDot(d, y(i), -a[i], t + 1 < stored ? s(slot(t + 1)) : nullptr, m);
    }
  }
  middle(d);
  if (stored > 0) {
    double yd = Dot(y(slot(stored - 1)), d, m);
    for (int t = stored - 1; t >= 0; --t) {
      const int i = slot(t);
      const double b = rho[i] * yd;
      yd = AxpyDot(d, s(i), a[i] - b, t > 0 ? y(slot(t - 1)) : nullptr, m);
    }
  }
}

}  // namespace jampack::vec
