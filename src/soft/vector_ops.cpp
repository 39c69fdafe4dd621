// The AVX2 forms of the vector loops of src/soft/vector_ops.h. Dot and AxpyDot: one 256-bit
// register holds the four partial sums s0..s3 of the SSE2 form (lane j sums the elements k with
// k % 4 == j, in the same order), every element gets the same multiply and add, the tail goes to
// s0 and the sums combine as (s0 + s1) + (s2 + s3): the same bits. AddScaled, MaxAbs, MaxNorm2
// and FireMix: the same operations per element, and maxima that do not depend on the order. Compiled for AVX2 by attribute only (the
// rest of the library stays baseline x86-64); chosen at start-up when the CPU has AVX2.
#include "vector_ops.h"

#include <algorithm>
#include <cmath>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define JAMPACK_HAVE_WIDE 1
#endif

namespace jampack::vec {
namespace detail {

#ifdef JAMPACK_HAVE_WIDE
namespace {
bool CpuHasAvx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
}
// (s0 + s1) + (s2 + s3) of the lanes, s0 with the tail already added.
inline double WideLanesSum(const double* l, double s0) { return (s0 + l[1]) + (l[2] + l[3]); }
// The largest of the four lanes (std::max's rule).
inline double WideLanesMax(const double* l) { return std::max(std::max(l[0], l[1]), std::max(l[2], l[3])); }
}  // namespace

bool wide = CpuHasAvx2();

__attribute__((target("avx2"))) double DotWide(const double* a, const double* b, std::size_t m) {
  __m256d s = _mm256_setzero_pd();
  std::size_t k = 0;
  for (; k + 4 <= m; k += 4) s = _mm256_add_pd(s, _mm256_mul_pd(_mm256_loadu_pd(a + k), _mm256_loadu_pd(b + k)));
  alignas(32) double l[4];
  _mm256_store_pd(l, s);
  double s0 = l[0];
  for (; k < m; ++k) s0 += a[k] * b[k];
  return WideLanesSum(l, s0);
}

__attribute__((target("avx2"))) double AxpyDotWide(double* d, const double* x, double c, const double* w,
                                                   std::size_t m) {
  std::size_t k = 0;
  const __m256d cc = _mm256_set1_pd(c);
  if (!w) {
    for (; k + 4 <= m; k += 4)
      _mm256_storeu_pd(d + k, _mm256_add_pd(_mm256_loadu_pd(d + k), _mm256_mul_pd(cc, _mm256_loadu_pd(x + k))));
    for (; k < m; ++k) d[k] += c * x[k];
    return 0.0;
  }
  __m256d s = _mm256_setzero_pd();
  for (; k + 4 <= m; k += 4) {
    const __m256d dk = _mm256_add_pd(_mm256_loadu_pd(d + k), _mm256_mul_pd(cc, _mm256_loadu_pd(x + k)));
    _mm256_storeu_pd(d + k, dk);
    s = _mm256_add_pd(s, _mm256_mul_pd(_mm256_loadu_pd(w + k), dk));
  }
  alignas(32) double l[4];
  _mm256_store_pd(l, s);
  double s0 = l[0];
  for (; k < m; ++k) {
    d[k] += c * x[k];
    s0 += w[k] * d[k];
  }
  return WideLanesSum(l, s0);
}

__attribute__((target("avx2"))) void AddScaledWide(double* y, const double* x, double a, const double* d,
                                                   std::size_t m) {
  std::size_t k = 0;
  const __m256d aa = _mm256_set1_pd(a);
  for (; k + 4 <= m; k += 4)
    _mm256_storeu_pd(y + k, _mm256_add_pd(_mm256_loadu_pd(x + k), _mm256_mul_pd(aa, _mm256_loadu_pd(d + k))));
  for (; k < m; ++k) y[k] = x[k] + a * d[k];
}

// (max with the accumulator second: a NaN element is passed over, as by std::max(r, x))
__attribute__((target("avx2"))) double MaxAbsWide(const double* x, std::size_t m, double start) {
  std::size_t k = 0;
  const __m256d sign = _mm256_set1_pd(-0.0);
  __m256d acc = _mm256_set1_pd(start);
  for (; k + 4 <= m; k += 4) acc = _mm256_max_pd(_mm256_andnot_pd(sign, _mm256_loadu_pd(x + k)), acc);
  alignas(32) double l[4];
  _mm256_store_pd(l, acc);
  double r = WideLanesMax(l);
  for (; k < m; ++k) r = std::max(r, std::fabs(x[k]));
  return r;
}

__attribute__((target("avx2"))) double MaxNorm2Wide(const double* x, const double* y, const double* z,
                                                    std::size_t n) {
  std::size_t k = 0;
  __m256d acc = _mm256_setzero_pd();
  for (; k + 4 <= n; k += 4) {
    const __m256d a = _mm256_loadu_pd(x + k), b = _mm256_loadu_pd(y + k), c = _mm256_loadu_pd(z + k);
    const __m256d v = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(a, a), _mm256_mul_pd(b, b)), _mm256_mul_pd(c, c));
    acc = _mm256_max_pd(v, acc);
  }
  alignas(32) double l[4];
  _mm256_store_pd(l, acc);
  double r = WideLanesMax(l);
  for (; k < n; ++k) r = std::max(r, x[k] * x[k] + y[k] * y[k] + z[k] * z[k]);
  return r;
}

__attribute__((target("avx2"))) void FireMixWide(double* v, double* dx, const double* F, double b, double c,
                                                 double dt, std::size_t m) {
  std::size_t k = 0;
  const __m256d bb = _mm256_set1_pd(b), cc = _mm256_set1_pd(c), tt = _mm256_set1_pd(dt);
  for (; k + 4 <= m; k += 4) {
    const __m256d vv =
        _mm256_add_pd(_mm256_mul_pd(bb, _mm256_loadu_pd(v + k)), _mm256_mul_pd(cc, _mm256_loadu_pd(F + k)));
    _mm256_storeu_pd(v + k, vv);
    _mm256_storeu_pd(dx + k, _mm256_mul_pd(tt, vv));
  }
  for (; k < m; ++k) {
    v[k] = b * v[k] + c * F[k];
    dx[k] = dt * v[k];
  }
}
#else
bool wide = false;
double DotWide(const double*, const double*, std::size_t) { return 0.0; }  // never called (wide is false)
double AxpyDotWide(double*, const double*, double, const double*, std::size_t) { return 0.0; }
void AddScaledWide(double*, const double*, double, const double*, std::size_t) {}
double MaxAbsWide(const double*, std::size_t, double) { return 0.0; }
double MaxNorm2Wide(const double*, const double*, const double*, std::size_t) { return 0.0; }
void FireMixWide(double*, double*, const double*, double, double, double, std::size_t) {}
#endif

}  // namespace detail

bool SetWide(bool on) {
  const bool before = detail::wide;
#ifdef JAMPACK_HAVE_WIDE
  static const bool have = detail::CpuHasAvx2();
  detail::wide = on && have;
#else
  (void)on;
#endif
  return before;
}

}  // namespace jampack::vec
