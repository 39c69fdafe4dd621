#include "jampack/stiffness/sparse_cholesky.h"

#include "jampack/core/error.h"

#include <cholmod.h>

#include <dlfcn.h>

#include <chrono>
#include <sstream>
#include <type_traits>

namespace jampack {
namespace {

static_assert(sizeof(SuiteSparse_long) == sizeof(std::int64_t), "CHOLMOD long must be 64-bit");


// CHOLMOD's error handler has no user pointer: the last message of this thread is kept here and
// read back by Check() right after the call.
thread_local std::string g_last_message;
void RecordError(int status, const char* file, int line, const char* message) {
  std::ostringstream s;
  s << (message ? message : "(no message)") << " (status " << status << ", " << (file ? file : "?") << ":" << line
    << ")";
  g_last_message = s.str();
}

// The BLAS under CHOLMOD, as recorded in the outputs: "OpenBLAS <kernels>" (OpenBLAS's own
// choice for this core, or OPENBLAS_CORETYPE's), or "" when the BLAS is not OpenBLAS.
std::string BlasName() {
  void* handle = dlopen("libopenblas.so.0", RTLD_LAZY | RTLD_NOLOAD);  // (loaded with CHOLMOD)
  using NameFn = char* (*)();
  const auto name = reinterpret_cast<NameFn>(dlsym(handle ? handle : RTLD_DEFAULT, "openblas_get_corename"));
  const char* core = name ? name() : nullptr;
  std::string out = core ? std::string("OpenBLAS ") + core : std::string();
  if (handle) dlclose(handle);
  return out;
}

const char* StatusName(int status) {
  switch (status) {
    case CHOLMOD_OK: return "ok";
    case CHOLMOD_NOT_INSTALLED: return "method not installed";
    case CHOLMOD_OUT_OF_MEMORY: return "out of memory";
    case CHOLMOD_TOO_LARGE: return "integer overflow (problem too large)";
    case CHOLMOD_INVALID: return "invalid input";
    case CHOLMOD_GPU_PROBLEM: return "GPU error";
    case CHOLMOD_NOT_POSDEF: return "matrix not positive definite";
    case CHOLMOD_DSMALL: return "tiny pivot";
    default: return "unknown status";
  }
}

const char* OrderingName(int o) {
  switch (o) {
    case CHOLMOD_NATURAL: return "natural";
    case CHOLMOD_GIVEN: return "given";
    case CHOLMOD_AMD: return "amd";
    case CHOLMOD_METIS: return "metis";
    case CHOLMOD_NESDIS: return "nesdis";
    case CHOLMOD_COLAMD: return "colamd";
    case CHOLMOD_POSTORDERED: return "postordered";
    default: return "unknown";
  }
}

// A non-owning cholmod_sparse view of a compressed Eigen matrix (upper triangle stored).
cholmod_sparse View(const SparseMatrix& a) {
  if (!a.isCompressed()) throw Error("cholmod: the matrix must be compressed");
  if (a.rows() != a.cols()) throw Error("cholmod: the matrix must be square");
  cholmod_sparse s{};
  s.nrow = static_cast<size_t>(a.rows());
  s.ncol = static_cast<size_t>(a.cols());
  s.nzmax = static_cast<size_t>(a.nonZeros());
  s.p = const_cast<std::int64_t*>(a.outerIndexPtr());
  s.i = const_cast<std::int64_t*>(a.innerIndexPtr());
  s.nz = nullptr;
  s.x = const_cast<double*>(a.valuePtr());
  s.z = nullptr;
  s.stype = 1;  // symmetric, upper triangle stored
  s.itype = CHOLMOD_LONG;
  s.xtype = CHOLMOD_REAL;
  s.dtype = CHOLMOD_DOUBLE;
  s.sorted = 1;
  s.packed = 1;
  return s;
}

}  // namespace

struct SparseCholesky::Impl {
  cholmod_common common{};
  cholmod_factor* factor = nullptr;
  bool started = false;
  bool usable = false;  // last factorisation succeeded
  std::int64_t n = -1;
  mutable CholeskyInfo info;

  // The one place where status codes become exceptions (errors) or are passed on (warnings).
  void Check(const char* what) {
    const int status = common.status;
    if (status >= CHOLMOD_OK) return;
    std::string msg = std::string("cholmod: ") + what + " failed: " + StatusName(status);
    if (!g_last_message.empty()) msg += " - " + g_last_message;
    g_last_message.clear();
    throw Error(msg);
  }
  void FreeFactor() {
    if (factor) cholmod_l_free_factor(&factor, &common);
    factor = nullptr;
    usable = false;
  }
  ~Impl() {
    FreeFactor();
    if (started) cholmod_l_finish(&common);
  }
};

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {
  if (!cholmod_l_start(&impl_->common)) throw Error("cholmod: cholmod_l_start failed");
  impl_->started = true;
  impl_->common.print = 0;  // the library never prints
  impl_->common.error_handler = &RecordError;
}

SparseCholesky::~SparseCholesky() = default;
SparseCholesky::SparseCholesky(SparseCholesky&&) noexcept = default;
SparseCholesky& SparseCholesky::operator=(SparseCholesky&&) noexcept = default;

void SparseCholesky::Analyze(const SparseMatrix& upper) {
  Impl& m = *impl_;
  m.FreeFactor();
  cholmod_sparse a = View(upper);
  const auto t0 = Clock::now();
  g_last_message.clear();
  m.factor = cholmod_l_analyze(&a, &m.common);
  m.Check("analyze");
  if (!m.factor) throw Error("cholmod: analyze returned no factor");
  m.n = upper.rows();
  m.info = CholeskyInfo{};
  m.info.n = m.n;
  m.info.matrix_nonzeros = upper.nonZeros();
  m.info.factor_nonzeros = m.common.lnz;
  m.info.flops = m.common.fl;
  m.info.ordering = OrderingName(m.factor->ordering);
  static const std::string blas = BlasName();  // (once per process)
  m.info.blas = blas;
  m.info.analyze_seconds = Since(t0);
}

bool SparseCholesky::Factorize(const SparseMatrix& upper, double shift) {
  Impl& m = *impl_;
  if (!(shift >= 0.0)) throw Error("cholmod: the shift must be >= 0");
  if (!m.factor || m.n != upper.rows()) Analyze(upper);
  cholmod_sparse a = View(upper);
  double beta[2] = {shift, 0.0};
  const auto t0 = Clock::now();
  g_last_message.clear();
  m.usable = false;
  cholmod_l_factorize_p(&a, beta, nullptr, 0, m.factor, &m.common);
  m.Check("factorize");
  m.info.factorize_seconds = Since(t0);
  m.info.shift = shift;
  m.info.supernodal = m.factor->is_super != 0;
  m.info.minor = static_cast<std::int64_t>(m.factor->minor);
  m.info.positive_definite = m.common.status != CHOLMOD_NOT_POSDEF && m.info.minor >= m.n;
  m.info.peak_memory_bytes = static_cast<double>(m.common.memory_usage);
  m.info.pivot_ratio = 0.0;
  if (m.info.positive_definite) {
    m.info.pivot_ratio = cholmod_l_rcond(m.factor, &m.common);
    m.Check("rcond");
  }
  m.usable = m.info.positive_definite;
  return m.usable;
}

Eigen::MatrixXd SparseCholesky::Solve(const Eigen::MatrixXd& b) const {
  Impl& m = *impl_;
  if (!m.usable) throw Error("cholmod: solve without a successful (positive definite) factorisation");
  if (b.rows() != m.n) throw Error("cholmod: right-hand side has the wrong number of rows");
  if (b.cols() == 0) return Eigen::MatrixXd(b.rows(), 0);
  cholmod_dense rhs{};
  rhs.nrow = static_cast<size_t>(b.rows());
  rhs.ncol = static_cast<size_t>(b.cols());
  rhs.nzmax = rhs.nrow * rhs.ncol;
  rhs.d = rhs.nrow;
  rhs.x = const_cast<double*>(b.data());
  rhs.z = nullptr;
  rhs.xtype = CHOLMOD_REAL;
  rhs.dtype = CHOLMOD_DOUBLE;
  const auto t0 = Clock::now();
  g_last_message.clear();
  cholmod_dense* x = cholmod_l_solve(CHOLMOD_A, m.factor, &rhs, &m.common);
  if (!x) {
    m.Check("solve");
    throw Error("cholmod: solve returned nothing");
  }
  Eigen::MatrixXd out = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(x->x), b.rows(), b.cols());
  cholmod_l_free_dense(&x, &m.common);
  m.Check("solve");
  m.info.solve_seconds = Since(t0);
  m.info.peak_memory_bytes = static_cast<double>(m.common.memory_usage);
  return out;
}

const CholeskyInfo& SparseCholesky::info() const { return impl_->info; }

bool SameWithoutPinned(const SparseMatrix& full, const SparseMatrix& reduced, std::int64_t pinned_row) {
  const std::int64_t n = full.rows(), p = pinned_row;
  if (p < 0 || p + 3 > n || reduced.rows() != n - 3 || reduced.cols() != n - 3 || full.cols() != n) return false;
  if (!full.isCompressed() || !reduced.isCompressed()) return false;
  const std::int64_t* fo = full.outerIndexPtr();
  const std::int64_t* fi = full.innerIndexPtr();
  const double* fv = full.valuePtr();
  const std::int64_t* ro = reduced.outerIndexPtr();
  const std::int64_t* ri = reduced.innerIndexPtr();
  const double* rv = reduced.valuePtr();
  for (std::int64_t c = 0, rc = 0; c < n; ++c) {
    if (c >= p && c < p + 3) continue;
    std::int64_t k = ro[rc];
    const std::int64_t k_end = ro[rc + 1];
    for (std::int64_t e = fo[c]; e < fo[c + 1]; ++e) {
      const std::int64_t r = fi[e];
      if (r >= p && r < p + 3) continue;
      if (k == k_end || ri[k] != (r < p ? r : r - 3) || rv[k] != fv[e]) return false;
      ++k;
    }
    if (k != k_end) return false;
    ++rc;
  }
  return true;
}

}  // namespace jampack
