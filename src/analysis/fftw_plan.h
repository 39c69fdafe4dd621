#pragma once
// Internal RAII boundary around FFTW3 (double precision): the one place where FFTW's null
// returns (allocation, planning) become jampack::Error. Plans are made with FFTW_ESTIMATE, which
// does not time candidate algorithms, so the same input gives bit-identical output on every run.
// FFTW's planner is not thread-safe: creating and destroying plans is serialised by a mutex;
// executing a plan on its own arrays is safe from any thread.
#include "jampack/core/error.h"

#include <fftw3.h>

#include <cstddef>
#include <mutex>
#include <sstream>

namespace jampack::detail {

inline std::mutex& FftwPlannerMutex() {
  static std::mutex m;
  return m;
}

// In-place real-to-complex 3-D transform of an n0 x n1 x n2 real array (row-major, n2 fastest),
// stored padded to n0 x n1 x 2 (n2/2 + 1) doubles; the output is n0 x n1 x (n2/2 + 1) complex
// numbers in the same memory (FFTW's in-place r2c layout), unnormalised:
//   out[a][b][c] = sum_{x,y,z} in[x][y][z] exp(-2 pi i (a x / n0 + b y / n1 + c z / n2)).
class FftwRealToComplex3d {
 public:
  FftwRealToComplex3d(int n0, int n1, int n2) : n0_(n0), n1_(n1), n2_(n2) {
    const std::size_t doubles = static_cast<std::size_t>(n0) * n1 * 2 * (n2 / 2 + 1);
    data_ = static_cast<double*>(fftw_malloc(doubles * sizeof(double)));
    if (!data_) {
      std::ostringstream s;
      s << "FFT: cannot allocate a " << n0 << " x " << n1 << " x " << n2 << " grid ("
        << doubles * sizeof(double) / 1048576.0 << " MiB)";
      throw Error(s.str());
    }
    {
      std::lock_guard<std::mutex> lock(FftwPlannerMutex());
      plan_ = fftw_plan_dft_r2c_3d(n0, n1, n2, data_, reinterpret_cast<fftw_complex*>(data_),
                                   FFTW_ESTIMATE);
    }
    if (!plan_) {
      fftw_free(data_);
      std::ostringstream s;
      s << "FFT: FFTW could not plan a " << n0 << " x " << n1 << " x " << n2
        << " real-to-complex transform";
      throw Error(s.str());
    }
  }
  ~FftwRealToComplex3d() {
    {
      std::lock_guard<std::mutex> lock(FftwPlannerMutex());
      fftw_destroy_plan(plan_);
    }
    fftw_free(data_);
  }
  FftwRealToComplex3d(const FftwRealToComplex3d&) = delete;
  FftwRealToComplex3d& operator=(const FftwRealToComplex3d&) = delete;

  // Real input element (x, y, z) before Execute(); padding columns are ignored by FFTW.
  double& Real(int x, int y, int z) { return data_[(static_cast<std::size_t>(x) * n1_ + y) * RowReals() + z]; }
  // Complex output element (a, b, c), c in [0, n2/2], after Execute(): {re, im}.
  const double* Complex(int a, int b, int c) const {
    return data_ + 2 * ((static_cast<std::size_t>(a) * n1_ + b) * (n2_ / 2 + 1) + c);
  }
  // Zero the whole array (input and padding).
  void Clear() {
    const std::size_t doubles = static_cast<std::size_t>(n0_) * n1_ * RowReals();
    for (std::size_t i = 0; i < doubles; ++i) data_[i] = 0.0;
  }
  void Execute() { fftw_execute(plan_); }

 private:
  std::size_t RowReals() const { return 2 * static_cast<std::size_t>(n2_ / 2 + 1); }
  int n0_, n1_, n2_;
  double* data_ = nullptr;
  fftw_plan plan_ = nullptr;
};

}  // namespace jampack::detail
