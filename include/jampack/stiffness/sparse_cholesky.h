#pragma once
// RAII wrapper around SuiteSparse CHOLMOD (the 64-bit "cholmod_l_" interface) for symmetric
// positive definite sparse matrices: analyse once, factorise (optionally A + shift I), solve for
// many right-hand sides.
//
// The one error boundary: every CHOLMOD status code is checked right after the call that set it.
// Errors (out of memory, integer overflow, invalid input) become jampack::Error with CHOLMOD's
// message; the warning "not positive definite" is returned as `false` from Factorize() (with the
// failing column in info().minor) so that callers can fall back; CHOLMOD never prints (its print
// level is 0 and its error handler only records the message). The cholmod_common workspace is
// started in the constructor and finished in the destructor; the factor is freed with it.
//
// CHOLMOD chooses a supernodal or simplicial factorisation and the fill-reducing ordering (AMD or
// METIS, whichever fills less) itself; both are reported. CHOLMOD uses the system BLAS (Debian:
// reference BLAS unless OpenBLAS is installed; the set-up installs the single-thread OpenBLAS).
// The BLAS and its kernels are reported in CholeskyInfo::blas (OpenBLAS chooses its kernels for
// the core, or takes OPENBLAS_CORETYPE's; they set the last bits of the results).
#include "jampack/stiffness/block_assembler.h"

#include <Eigen/Dense>

#include <cstdint>
#include <memory>
#include <string>

namespace jampack {

struct CholeskyInfo {
  std::int64_t n = 0;              // matrix size
  std::int64_t matrix_nonzeros = 0;  // stored entries of the upper triangle
  double factor_nonzeros = 0.0;    // entries of L (CHOLMOD's lnz)
  double flops = 0.0;              // floating-point operations of the factorisation (CHOLMOD's fl)
  bool supernodal = false;
  std::string ordering;            // "amd", "metis", "nesdis", "natural", ...
  std::string blas;                // "OpenBLAS Haswell", ...; "" if the BLAS is not OpenBLAS
  double shift = 0.0;              // the factorisation was of A + shift I
  bool positive_definite = false;  // of the last Factorize()
  std::int64_t minor = 0;          // first column where it failed (== n when positive definite)
  // Smallest / largest pivot of a successful factorisation (CHOLMOD's rcond: (min/max diag L)^2
  // for LL^T, min/max |D| for LDL^T); a rough reciprocal condition number. 0 if it failed.
  double pivot_ratio = 0.0;
  double peak_memory_bytes = 0.0;  // CHOLMOD's own peak memory use
  double analyze_seconds = 0.0, factorize_seconds = 0.0, solve_seconds = 0.0;  // wall time
};

class SparseCholesky {
 public:
  SparseCholesky();   // Error if CHOLMOD cannot start
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;
  SparseCholesky(SparseCholesky&&) noexcept;
  SparseCholesky& operator=(SparseCholesky&&) noexcept;

  // Symbolic analysis of the pattern of `upper` (square, compressed, upper triangle stored).
  void Analyze(const SparseMatrix& upper);
  // Numeric factorisation of upper + shift * I (shift >= 0; the pattern of the analysed matrix).
  // Analyses first if not done. Returns true if positive definite; false if CHOLMOD reports the
  // matrix not positive definite (then Solve() throws until a factorisation succeeds).
  bool Factorize(const SparseMatrix& upper, double shift = 0.0);
  // Solves (A + shift I) X = B for every column of B (rows = n).
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& b) const;

  const CholeskyInfo& info() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A factorisation kept for reuse: the positive definite CHOLMOD factor of `upper`, a stiffness
// matrix with one grain's three translation rows and columns removed (the grain pinned, as the
// moduli do), and where those rows were. The lowest modes (modes.h) of the same matrix take it
// instead of factorising H - sigma I a second time: with x and y orthogonal to the rigid
// translations, H y = x has the solution with the pinned grain at rest, so
// P E (reduced H)^-1 R P x = H^+ x (R drops the three rows, E puts zeros back, P projects out the
// translations). Before using it they check that their own matrix, without those rows and
// columns, equals `upper` entry for entry.
struct PinnedFactor {
  SparseCholesky chol;          // of `upper`, positive definite
  SparseMatrix upper;           // the factorised matrix (upper triangle)
  std::int64_t pinned_row = 0;  // first of the three removed rows, in the numbering with them
};

// True when `full` (upper triangle) without rows and columns [pinned_row, pinned_row + 3) is
// `reduced`, entry for entry (same pattern, same values).
bool SameWithoutPinned(const SparseMatrix& full, const SparseMatrix& reduced, std::int64_t pinned_row);

}  // namespace jampack
