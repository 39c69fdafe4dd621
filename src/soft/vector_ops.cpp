// The AVX2 forms of vec::Dot and vec::AxpyDot (src/soft/vector_ops.h): one 256-bit register holds
// the four partial sums s0..s3 of the SSE2 form (lane j sums the elements k with k % 4 == j, in
// the same order), every element gets the same multiply and add, the tail goes to s0 and the
// sums combine as (s0 + s1) + (s2 + s3): the same bits. Compiled for AVX2 by attribute only (the
// rest of the library stays baseline x86-64); chosen at start-up when the CPU has AVX2.
#include "vector_ops.h"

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
#else
bool wide = false;
double DotWide(const double*, const double*, std::size_t) { return 0.0; }  // never called (wide is false)
double AxpyDotWide(double*, const double*, double, const double*, std::size_t) { return 0.0; }
#endif

}  // namespace detail

bool SetWide(bool on) {
  const bool before = detail::wide;
#ifdef JAMPACK_HAVE_WIDE
  static const bool have = __builtin_cpu_supports("avx2");
  detail::wide = on && have;
#else
  (void)on;
#endif
  return before;
}

}  // namespace jampack::vec
