// The frictional stiffness matrix and moduli (include/jampack/stiffness/frictional_stiffness.h).
#include "jampack/stiffness/frictional_stiffness.h"

#include "stiffness_internal.h"
#include "jampack/contact/mindlin.h"
#include "jampack/core/error.h"
#include "jampack/stiffness/hessian.h"  // SelectStiffnessNetwork
#include "jampack/stiffness/sparse_cholesky.h"

#include <Eigen/Dense>
#include <Eigen/UmfPackSupport>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <utility>

namespace jampack {
namespace {

// GMRES on K X = Xi (PreconditionedGmres below): relative residual, restart length, step budget.
constexpr double kKrylovTolerance = 1e-12;
constexpr int kKrylovRestart = 40;
constexpr int kKrylovSteps = 400;

// The unknowns of grain i: its translation (unless pinned or a rattler) and R theta.
std::vector<std::int64_t> GrainDofs(const FrictionalStiffnessSystem& sys, std::size_t i) {
  std::vector<std::int64_t> idx;
  for (std::int64_t q : {sys.translation_dof[i], sys.rotation_dof[i]})
    if (q >= 0)
      for (int a = 0; a < 3; ++a) idx.push_back(q + a);
  return idx;
}

// The upper triangle of (k + k^T) / 2, for CHOLMOD.
SparseMatrix SymmetricPartUpper(const Eigen::SparseMatrix<double>& k) {
  const Eigen::SparseMatrix<double> kt = k.transpose();
  const Eigen::SparseMatrix<double> sym = 0.5 * (k + kt);
  SparseMatrix upper = sym.triangularView<Eigen::Upper>();
  upper.makeCompressed();
  return upper;
}

// Voigt vector of the symmetric part of a 3x3 matrix.
Vector6 SymVoigt(const Mat3& m) { return StressVoigt(0.5 * (m + m.transpose())); }

// One LU back end: factorise K + shift I, solve. The sparse one is UMFPACK with 64-bit indices
// (its 32-bit interface runs out of integer workspace at N = 10^4, 6N = 60 000 rows).
class LuSolver {
 public:
  using LongMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, SuiteSparse_long>;
  explicit LuSolver(bool dense) : dense_(dense) {}
  bool Factor(const Eigen::SparseMatrix<double>& k, double shift) {
    if (dense_) {
      if (k.rows() > 20000) throw Error("moduli: the dense solver is for small systems (at most 20000 rows)");
      Eigen::MatrixXd a = Eigen::MatrixXd(k);
      a.diagonal().array() += shift;
      dlu_.compute(a);
      return dlu_.rank() == a.rows();
    }
    a_ = k;
    if (shift != 0.0)
      for (Eigen::Index i = 0; i < a_.rows(); ++i) a_.coeffRef(i, i) += shift;
    a_.makeCompressed();
    slu_.compute(a_);
    if (slu_.umfpackFactorizeReturncode() == UMFPACK_ERROR_out_of_memory)
      throw Error("moduli: UMFPACK ran out of memory factorising the frictional stiffness matrix (" +
                  std::to_string(a_.rows()) + " rows)");
    return slu_.info() == Eigen::Success;
  }
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& b) {
    if (dense_) return dlu_.solve(b);
    Eigen::MatrixXd x = slu_.solve(b);
    if (slu_.info() != Eigen::Success) throw Error("moduli: the UMFPACK solve failed");
    return x;
  }
  std::string Describe() const { return dense_ ? "dense LU (full pivoting)" : "umfpack LU"; }

 private:
  bool dense_;
  Eigen::FullPivLU<Eigen::MatrixXd> dlu_;
  LongMatrix a_;  // UMFPACK keeps a reference to the factorised matrix
  Eigen::UmfPackLU<LongMatrix> slu_;
};

// GMRES(restart) for K X = B, all columns in lockstep, right-preconditioned by the CHOLMOD factor
// of the symmetric part Ks = (K + K^T)/2: each step applies Ks^-1 to every active column in one
// multi-column solve. Ks^-1 K = I + Ks^-1 Ka (Ka the antisymmetric part) has its eigenvalues on
// the line 1 + i y (Ks positive definite), so a packing whose matrix is symmetric (every contact
// sticking, springs unloaded) converges at once and sliding contacts add a few steps. The
// preconditioned directions Z_j = Ks^-1 v_j are kept (flexible GMRES), so the update x += Z y
// needs no further solve. A column is converged when its true residual |b - K x| <= tolerance
// |b|. Returns false if some column is not converged within max_steps.
struct KrylovResult {
  int steps = 0;             // Arnoldi steps (preconditioner applications after the first)
  double residual = 0.0;     // max over columns of |b - K x| / |b|
};
bool PreconditionedGmres(const Eigen::SparseMatrix<double>& k, const SparseCholesky& ks, const Eigen::MatrixXd& b,
                         double tolerance, int restart, int max_steps, Eigen::MatrixXd* x, KrylovResult* result) {
  const Eigen::Index n = b.rows(), m = b.cols();
  *x = ks.Solve(b);
  Eigen::VectorXd bnorm = b.colwise().norm().transpose();
  for (Eigen::Index c = 0; c < m; ++c)
    if (bnorm(c) == 0.0) bnorm(c) = 1.0;
  auto residuals = [&](Eigen::MatrixXd* r) {
    *r = b - k * *x;
    return (r->colwise().norm().transpose().array() / bnorm.array()).eval();
  };
  Eigen::MatrixXd r;
  Eigen::ArrayXd rel = residuals(&r);
  int steps = 0;
  while ((rel > tolerance).any() && steps < max_steps) {
    std::vector<Eigen::Index> active;
    for (Eigen::Index c = 0; c < m; ++c)
      if (rel(c) > tolerance) active.push_back(c);
    const Eigen::Index a = static_cast<Eigen::Index>(active.size());
    std::vector<Eigen::MatrixXd> v(a, Eigen::MatrixXd(n, restart + 1)), z(a, Eigen::MatrixXd(n, restart));
    std::vector<Eigen::MatrixXd> h(a, Eigen::MatrixXd::Zero(restart + 1, restart));
    std::vector<Eigen::VectorXd> g(a, Eigen::VectorXd::Zero(restart + 1)), cs(a, Eigen::VectorXd(restart)),
        sn(a, Eigen::VectorXd(restart));
    std::vector<int> used(a, 0);
    std::vector<char> done(a, 0);
    for (Eigen::Index q = 0; q < a; ++q) {
      const double beta = r.col(active[q]).norm();
      v[q].col(0) = r.col(active[q]) / beta;
      g[q](0) = beta;
    }
    for (int j = 0; j < restart && steps < max_steps; ++j) {
      std::vector<Eigen::Index> live;
      for (Eigen::Index q = 0; q < a; ++q)
        if (!done[q]) live.push_back(q);
      if (live.empty()) break;
      Eigen::MatrixXd vj(n, static_cast<Eigen::Index>(live.size()));
      for (std::size_t l = 0; l < live.size(); ++l) vj.col(l) = v[live[l]].col(j);
      const Eigen::MatrixXd zj = ks.Solve(vj);
      const Eigen::MatrixXd w = k * zj;
      ++steps;
      for (std::size_t l = 0; l < live.size(); ++l) {
        const Eigen::Index q = live[l];
        z[q].col(j) = zj.col(l);
        Eigen::VectorXd wq = w.col(l);
        for (int i = 0; i <= j; ++i) {  // modified Gram-Schmidt
          h[q](i, j) = v[q].col(i).dot(wq);
          wq -= h[q](i, j) * v[q].col(i);
        }
        h[q](j + 1, j) = wq.norm();
        const bool breakdown = !(h[q](j + 1, j) > 0.0);  // the Krylov space is invariant: x exact
        if (!breakdown) v[q].col(j + 1) = wq / h[q](j + 1, j);
        for (int i = 0; i < j; ++i) {  // earlier Givens rotations
          const double t = cs[q](i) * h[q](i, j) + sn[q](i) * h[q](i + 1, j);
          h[q](i + 1, j) = -sn[q](i) * h[q](i, j) + cs[q](i) * h[q](i + 1, j);
          h[q](i, j) = t;
        }
        const double rho = std::hypot(h[q](j, j), h[q](j + 1, j));
        cs[q](j) = rho > 0.0 ? h[q](j, j) / rho : 1.0;
        sn[q](j) = rho > 0.0 ? h[q](j + 1, j) / rho : 0.0;
        h[q](j, j) = rho;
        h[q](j + 1, j) = 0.0;
        g[q](j + 1) = -sn[q](j) * g[q](j);
        g[q](j) *= cs[q](j);
        used[q] = j + 1;
        // The estimate drives the stop; the true residual below decides convergence.
        if (breakdown || std::abs(g[q](j + 1)) <= 0.1 * tolerance * bnorm(active[q])) done[q] = 1;
      }
    }
    for (Eigen::Index q = 0; q < a; ++q) {
      const int u = used[q];
      if (u == 0) continue;
      const Eigen::VectorXd y =
          h[q].topLeftCorner(u, u).triangularView<Eigen::Upper>().solve(g[q].head(u));
      x->col(active[q]) += z[q].leftCols(u) * y;
    }
    rel = residuals(&r);
  }
  result->steps = steps;
  result->residual = rel.maxCoeff();
  return (rel <= tolerance).all();
}

}  // namespace

bool FrictionalStiffnessOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (!std::isfinite(friction) || friction < 0.0)
    s << "frictional stiffness: friction must be finite and >= 0 (got " << friction << ")";
  else if (min_contacts < 0)
    s << "frictional stiffness: rattler threshold (minimum contacts) must be >= 0 (got " << min_contacts << ")";
  else if (!std::isfinite(spin_tolerance) || !(spin_tolerance > 0.0) || spin_tolerance >= 1.0)
    s << "frictional stiffness: the free-spin tolerance must be in (0, 1) (got " << spin_tolerance << ")";
  else
    return true;
  if (why) *why = s.str();
  return false;
}

double FrictionalResidual(const std::vector<FrictionalContact>& contacts, std::size_t n) {
  if (contacts.empty()) return 0.0;
  std::vector<Vec3> f(n, Vec3::Zero()), tau(n, Vec3::Zero());
  double sum = 0.0;
  for (const FrictionalContact& c : contacts) {
    if (c.i >= n || c.j >= n) throw Error("moduli: a contact names a grain beyond n");
    const Vec3 nrm = c.branch.normalized();
    const Vec3 fi = c.normal_force * nrm + c.tangential;
    f[c.i] += fi;
    f[c.j] -= fi;
    const Vec3 t = -nrm.cross(c.tangential);  // T / R on both grains
    tau[c.i] += t;
    tau[c.j] += t;
    sum += c.normal_force;
  }
  const double mean = sum / double(contacts.size());
  double mx = 0.0;
  for (std::size_t i = 0; i < n; ++i) mx = std::max({mx, f[i].norm(), tau[i].norm()});
  return mean > 0.0 ? mx / mean : 0.0;
}

FrictionalStiffnessSystem AssembleFrictionalStiffness(const std::vector<FrictionalContact>& contacts, std::size_t n,
                                                      const FrictionalStiffnessOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  FrictionalStiffnessSystem sys;
  sys.n = n;
  sys.rotations = options.friction > 0.0;
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  pairs.reserve(contacts.size());
  for (std::size_t c = 0; c < contacts.size(); ++c) {
    const FrictionalContact& fc = contacts[c];
    if (fc.i >= n || fc.j >= n || fc.i == fc.j) {
      std::ostringstream s;
      s << "frictional stiffness: contact " << c << " (" << fc.i << ", " << fc.j << ") is not a pair of grains < " << n;
      throw Error(s.str());
    }
    const double r = fc.branch.norm();
    if (!(r > 0.0) || !std::isfinite(r) || !std::isfinite(fc.normal_force) || !std::isfinite(fc.normal_stiffness) ||
        !std::isfinite(fc.tangential_stiffness) || !fc.tangential.allFinite()) {
      std::ostringstream s;
      s << "frictional stiffness: contact " << c << " (" << fc.i << ", " << fc.j
        << ") has a zero or non-finite branch vector, force or stiffness";
      throw Error(s.str());
    }
    pairs.emplace_back(fc.i, fc.j);
  }
  StiffnessNetwork net =
      SelectStiffnessNetwork(n, pairs, sys.rotations ? options.min_contacts : 4, options.pin_one_particle);
  sys.rattler = std::move(net.rattler);
  sys.n_rattlers = net.n_rattlers;
  sys.kept = std::move(net.kept);
  sys.pinned = net.pinned;
  for (std::size_t c : sys.kept) sys.sliding += contacts[c].sliding && sys.rotations ? 1 : 0;
  sys.translation_dof.assign(n, -1);
  sys.rotation_dof.assign(n, -1);
  std::int64_t next = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (sys.rattler[i]) continue;
    if (i != sys.pinned) {
      sys.translation_dof[i] = next;
      next += 3;
    }
    if (sys.rotations) {
      sys.rotation_dof[i] = next;
      next += 3;
    }
  }
  const Eigen::Index dofs = next;
  sys.xi = Eigen::MatrixXd::Zero(dofs, 6);
  sys.stress_response = Eigen::MatrixXd::Zero(6, dofs);
  Mat3 unit[6];
  for (int a = 0; a < 6; ++a) unit[a] = VoigtUnitStrain(a);

  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(sys.kept.size() * (sys.rotations ? 144 : 36));
  auto add = [&trip](std::int64_t r0, std::int64_t c0, const Mat3& m, double sign) {
    if (r0 < 0 || c0 < 0) return;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        if (m(a, b) != 0.0) trip.emplace_back(int(r0 + a), int(c0 + b), sign * m(a, b));
  };
  for (std::size_t c : sys.kept) {
    const FrictionalContact& fc = contacts[c];
    const Vec3& d = fc.branch;
    const double r = d.norm();
    const Vec3 nrm = d / r;
    const kernel::ContactTangent t =
        kernel::LinearisedContact(nrm, r, fc.normal_force, fc.normal_stiffness,
                                  sys.rotations ? fc.tangential_stiffness : 0.0,
                                  sys.rotations ? fc.tangential : Vec3::Zero(), options.friction, fc.sliding);
    const Vec3 f = fc.normal_force * nrm + (sys.rotations ? fc.tangential : Vec3::Zero());  // force on i
    const std::int64_t xi_ = sys.translation_dof[fc.i], xj = sys.translation_dof[fc.j];
    const std::int64_t qi = sys.rotation_dof[fc.i], qj = sys.rotation_dof[fc.j];
    // K = -d(F, T/R)/d(x, R theta): rows F_i (+), F_j (-), tau_i, tau_j; dd = dx_i - dx_j, dw = dq_i + dq_j.
    add(xi_, xi_, t.a, 1.0);
    add(xi_, xj, t.a, -1.0);
    add(xj, xi_, t.a, -1.0);
    add(xj, xj, t.a, 1.0);
    if (sys.rotations) {
      for (std::int64_t col : {qi, qj}) {
        add(xi_, col, t.b, 1.0);
        add(xj, col, t.b, -1.0);
      }
      for (std::int64_t row : {qi, qj}) {
        add(row, xi_, t.c, 1.0);
        add(row, xj, t.c, -1.0);
        add(row, qi, t.d, 1.0);
        add(row, qj, t.d, 1.0);
      }
    }
    // Xi = -d(F, T/R)/de: the affine strain moves d by E_a d.
    Eigen::Matrix<double, 3, 6> fa, ta;
    for (int a = 0; a < 6; ++a) {
      const Vec3 ed = unit[a] * d;
      fa.col(a) = t.a * ed;
      ta.col(a) = t.c * ed;
      // V sigma_t = -sum_c sym(f (x) d): its affine change, and the volume-free part of C_aff.
      const Vec3 df = -t.a * ed;
      sys.affine_response.col(a) -= SymVoigt(df * d.transpose() + f * ed.transpose());
    }
    if (xi_ >= 0) sys.xi.middleRows<3>(xi_) += fa;
    if (xj >= 0) sys.xi.middleRows<3>(xj) -= fa;
    if (sys.rotations) {
      sys.xi.middleRows<3>(qi) += ta;
      sys.xi.middleRows<3>(qj) += ta;
    }
    // S = d(V sigma_t)/d(x, R theta): df = -a dd - b dw, and d itself moves by dd.
    Eigen::Matrix<double, 6, 3> sd, sw;
    for (int k = 0; k < 3; ++k) {
      const Vec3 e = Vec3::Unit(k);
      sd.col(k) = -SymVoigt(-(t.a * e) * d.transpose() + f * e.transpose());
      sw.col(k) = -SymVoigt(-(t.b * e) * d.transpose());
    }
    if (xi_ >= 0) sys.stress_response.middleCols<3>(xi_) += sd;
    if (xj >= 0) sys.stress_response.middleCols<3>(xj) -= sd;
    if (sys.rotations) {
      sys.stress_response.middleCols<3>(qi) += sw;
      sys.stress_response.middleCols<3>(qj) += sw;
    }
    sys.tension_volume -= f * d.transpose();
  }
  sys.tension_volume = (0.5 * (sys.tension_volume + sys.tension_volume.transpose())).eval();
  sys.stiffness.resize(dofs, dofs);
  sys.stiffness.setFromTriplets(trip.begin(), trip.end());
  sys.stiffness.makeCompressed();
  if (sys.rotations && dofs > 0) {
    const double limit = options.spin_tolerance * sys.stiffness.diagonal().mean();
    for (std::size_t i = 0; i < n; ++i) {
      if (sys.rotation_dof[i] < 0) continue;
      const std::vector<std::int64_t> idx = GrainDofs(sys, i);
      const int m = static_cast<int>(idx.size());
      Eigen::MatrixXd d(m, m);
      for (int a = 0; a < m; ++a)
        for (int b = 0; b < m; ++b) d(a, b) = sys.stiffness.coeff(idx[a], idx[b]);
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (d + d.transpose()));
      for (int a = 0; a < m; ++a) {
        if (!(es.eigenvalues()(a) <= limit)) continue;
        FrictionalStiffnessSystem::FreeSpin f{i, Eigen::Matrix<double, 6, 1>::Zero()};
        f.motion.tail(m) = es.eigenvectors().col(a).normalized();
        sys.free_spins.push_back(f);
      }
    }
  }
  return sys;
}

void PinFreeSpins(const FrictionalStiffnessSystem& sys, double k, Eigen::SparseMatrix<double>* m) {
  for (const FrictionalStiffnessSystem::FreeSpin& f : sys.free_spins) {
    const std::vector<std::int64_t> idx = GrainDofs(sys, f.grain);
    const int m6 = static_cast<int>(idx.size());
    const Eigen::VectorXd v = f.motion.tail(m6);
    for (int a = 0; a < m6; ++a)
      for (int b = 0; b < m6; ++b) m->coeffRef(idx[a], idx[b]) += k * v(a) * v(b);
  }
  m->makeCompressed();
}

ModuliSummary ComputeFrictionalModuliFromContacts(const ModuliOptions& options, double friction,
                                                  const std::vector<FrictionalContact>& contacts, std::size_t n,
                                                  double volume, double phi, std::unique_ptr<PinnedFactor>* keep) {
  const auto t_start = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (options.solver == ModuliOptions::Solver::kEigenLdlt)
    throw Error("moduli: the eigen solver (SimplicialLDLT) needs a symmetric matrix; the frictional one is not: use "
                "cholmod, umfpack or dense");
  if (n == 0) throw Error("moduli: the packing has no grains");
  if (!std::isfinite(volume) || !(volume > 0.0)) throw Error("moduli: the cell volume must be finite and > 0 m^3");
  ModuliSummary s;
  s.frictional = true;
  s.friction = friction;
  s.n = n;
  s.volume = volume;
  s.phi = phi;
  s.contacts = contacts.size();
  s.residual = FrictionalResidual(contacts, n);
  if (options.require_equilibrium && s.residual > options.max_residual) {
    std::ostringstream m;
    m << "moduli: the state is not in force and torque balance: residual max(|F_i|, |T_i|/R_i)/<F_n> = "
      << s.residual << " is above the tolerance " << options.max_residual
      << " (equilibrate it first; the linear-response formulae assume equilibrium)";
    throw Error(m.str());
  }
  std::vector<std::string> notes;
  if (s.residual > options.max_residual)
    notes.push_back("WARNING not in force balance (residual " + Fmt("%.2e", s.residual) + "): moduli are approximate");

  auto t0 = Clock::now();
  FrictionalStiffnessOptions fo;
  fo.friction = friction;
  fo.min_contacts = options.min_contacts;
  const FrictionalStiffnessSystem sys = AssembleFrictionalStiffness(contacts, n, fo);
  s.assembly_seconds = Since(t0);
  s.rotations = sys.rotations;
  s.sliding = sys.sliding;
  s.n_rattlers = sys.n_rattlers;
  s.n_nonrattlers = n - sys.n_rattlers;
  s.contacts_nonrattler = sys.kept.size();
  s.z_nonrattler = s.n_nonrattlers ? 2.0 * double(sys.kept.size()) / double(s.n_nonrattlers) : 0.0;
  s.z_iso_generalised =
      sys.rotations && s.n_nonrattlers ? 4.0 + 2.0 * double(sys.sliding) / (3.0 * double(s.n_nonrattlers)) : 0.0;
  s.pinned = sys.pinned;
  s.dofs = sys.dofs();
  s.hessian_nonzeros = sys.stiffness.nonZeros();

  double mean_force = 0.0, removed = 0.0;
  std::vector<char> kept(contacts.size(), 0);
  for (std::size_t c : sys.kept) kept[c] = 1;
  for (std::size_t c = 0; c < contacts.size(); ++c) {
    const FrictionalContact& fc = contacts[c];
    const Vec3 f = fc.normal_force * fc.branch.normalized() + (friction > 0.0 ? fc.tangential : Vec3::Zero());
    s.stress += f * fc.branch.transpose();
    mean_force += fc.normal_force;
    if (!kept[c]) removed = std::max(removed, fc.normal_force);
  }
  s.stress = (0.5 * (s.stress + s.stress.transpose()) / volume).eval();
  s.pressure = s.stress.trace() / 3.0;
  if (!contacts.empty()) mean_force /= double(contacts.size());
  s.removed_force = mean_force > 0.0 ? removed / mean_force : 0.0;
  s.stress_kept = -sys.tension_volume / volume;
  const Mat3 tension = -s.stress_kept;
  // C_aff e = (1/V) d(V sigma_t)|affine - sigma_t tr(E); the Born part alone is not separable
  // with tangential springs, so c_born holds the fixed-volume term (1/V) d(V sigma_t)/de.
  s.c_born = sys.affine_response / volume;
  const Vector6 tv = StressVoigt(tension);
  for (int b = 0; b < 6; ++b) s.c_affine.col(b) = s.c_born.col(b) - (b < 3 ? tv : Vector6::Zero());

  Matrix6 correction = Matrix6::Zero();
  if (sys.dofs() > 0) {
    t0 = Clock::now();
    // Free spins: zero modes, not instabilities (PinFreeSpins; they carry no force or stress).
    Eigen::SparseMatrix<double> kmat = sys.stiffness;
    s.free_spins = sys.free_spins.size();
    if (!sys.free_spins.empty()) {
      PinFreeSpins(sys, sys.stiffness.diagonal().mean(), &kmat);
      notes.push_back(std::to_string(s.free_spins) +
                      " free spin(s) (rotation axes the contacts leave free: zero modes, not instabilities) pinned");
    }
    // Stability: the symmetric part of K, positive definite (CHOLMOD).
    SparseCholesky chol;
    SparseMatrix upper = SymmetricPartUpper(kmat);
    const bool pd = chol.Factorize(upper, 0.0);
    s.positive_definite = pd && chol.info().pivot_ratio >= options.singular_pivot_ratio;
    s.factor = chol.info();
    // Solve K X = Xi: GMRES preconditioned by that factor when it is positive definite (the
    // default); UMFPACK's sparse LU (or the dense LU) when asked, when GMRES does not converge,
    // and for the regularised K + shift I when the symmetric part is not positive definite.
    Eigen::MatrixXd x;
    bool solved = false;
    if (s.positive_definite && options.solver == ModuliOptions::Solver::kCholmod) {
      KrylovResult kr;
      solved = PreconditionedGmres(kmat, chol, sys.xi, kKrylovTolerance, kKrylovRestart, kKrylovSteps, &x,
                                   &kr);
      s.solve_iterations = kr.steps;
      s.solve_residual = kr.residual;
      s.factor_seconds = Since(t0);
      s.solve_seconds = 0.0;  // inside factor_seconds: the iterations interleave solves and products
      if (solved)
        s.solver = "cholmod-preconditioned GMRES (" + std::to_string(kr.steps) + " steps)";
      else
        notes.push_back("GMRES preconditioned by the symmetric part did not reach the relative residual " +
                        Fmt("%.0e", kKrylovTolerance) + " in " + std::to_string(kr.steps) + " steps (reached " +
                        Fmt("%.2e", kr.residual) + "): solved by UMFPACK's LU");
    }
    if (!solved) {
      LuSolver lu(options.solver == ModuliOptions::Solver::kDense);
      bool ok = s.positive_definite && lu.Factor(kmat, 0.0);
      if (!ok) {
        s.shift = options.regularization * kmat.diagonal().mean();
        s.regularized = true;
        if (!lu.Factor(kmat, s.shift)) {
          std::ostringstream m;
          m << "moduli: the frictional stiffness matrix is singular even with the shift " << s.shift
            << " N/m (factorisation of K + shift I failed)";
          throw Error(m.str());
        }
        notes.push_back("symmetric part of K not positive definite (sliding contacts' non-symmetric coupling, zero "
                        "modes or an unstable direction): solved with K + " + Fmt("%.3g", s.shift) +
                        " N/m I (relative shift " + Fmt("%.0e", options.regularization) + ")");
      }
      s.factor_seconds = Since(t0);
      t0 = Clock::now();
      x = lu.Solve(sys.xi);
      s.solve_seconds = Since(t0);
      s.solver = lu.Describe();
      const double shift = s.regularized ? s.shift : 0.0;
      Eigen::MatrixXd res = sys.xi - kmat * x - shift * x;
      s.solve_residual = 0.0;
      for (Eigen::Index c = 0; c < x.cols(); ++c)
        if (sys.xi.col(c).norm() > 0.0)
          s.solve_residual = std::max(s.solve_residual, res.col(c).norm() / sys.xi.col(c).norm());
    }
    correction = (sys.stress_response * x) / volume;
    if (keep && s.positive_definite)
      *keep = KeepPinnedFactor(std::move(chol), std::move(upper), sys.rattler, sys.pinned, sys.rotations ? 6 : 3);
  } else {
    s.positive_definite = false;
    s.solver = "none";
    notes.push_back("no rigid network: every grain is a rattler");
  }
  s.c_relaxed = s.c_affine - correction;
  notes.push_back(std::to_string(s.sliding) + " of " + std::to_string(s.contacts_nonrattler) +
                  " kept contacts sliding" + (sys.rotations ? ", rotations included" : ", mu = 0: no rotations"));
  FinishModuliSummary(options, phi, notes, s);
  s.wall_seconds = Since(t_start);
  return s;
}

ModuliSummary ComputeFrictionalModuli(const ModuliOptions& options, const FrictionalOptions& law, const State& state) {
  const std::vector<FrictionalContact> contacts = FrictionalContacts(law, state);
  return ComputeFrictionalModuliFromContacts(options, law.material.friction, contacts, state.packing.size(),
                                             state.packing.box.Volume(), state.packing.PackingFraction());
}

LowestModesSummary LowestFrictionalModes(const LowestModesOptions& options, double friction,
                                         const std::vector<FrictionalContact>& contacts, std::size_t n,
                                         const PinnedFactor* reuse) {
  const auto t_start = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (n == 0) throw Error("modes: the packing has no grains");
  LowestModesSummary s;
  s.n = n;
  s.contacts = contacts.size();
  auto t0 = Clock::now();
  FrictionalStiffnessOptions fo;
  fo.friction = friction;
  fo.min_contacts = options.min_contacts;
  fo.pin_one_particle = false;  // translations projected out, not pinned
  fo.spin_tolerance = options.zero_tolerance;
  const FrictionalStiffnessSystem sys = AssembleFrictionalStiffness(contacts, n, fo);
  Eigen::SparseMatrix<double> kmat = sys.stiffness;  // free spins pinned, as in the moduli
  s.free_spins = sys.free_spins.size();
  if (!sys.free_spins.empty()) PinFreeSpins(sys, sys.stiffness.diagonal().mean(), &kmat);
  const SparseMatrix upper = SymmetricPartUpper(kmat);
  s.assembly_seconds = Since(t0);
  s.network = sys.rotations ? "frictional stiffness matrix, symmetric part (mu = " + Fmt("%.6g", friction) + ")"
                            : "frictional stiffness matrix at mu = 0 (the frictionless Hessian)";
  s.n_rattlers = sys.n_rattlers;
  s.n_nonrattlers = n - sys.n_rattlers;
  s.contacts_nonrattler = sys.kept.size();
  s.dofs = sys.dofs();
  const int mc = sys.rotations ? options.min_contacts : 4;
  s.rattlers = "removed recursively (fewer than " + std::to_string(mc) + " contacts): " + std::to_string(s.n_rattlers) +
               " rattlers, their trivial zero modes not counted";
  // The spectrum of a packing with sliding contacts has clusters of near-degenerate negative and
  // zero eigenvalues (N = 1000, 1e6 Pa, mu = 0.3: k = 20 with modes.h's 41 Lanczos vectors did not
  // converge in 1000 restarts; 60 converged in 0.5 s): a larger default basis.
  LowestModesOptions lo = options;
  if (lo.krylov_dimension == 0 && sys.rotations) lo.krylov_dimension = std::max(3 * lo.k, lo.k + 40);
  LowestModesOfMatrix(lo, upper, sys.rotations ? 6 : 3, s, reuse);
  if (s.termination == Termination::kConverged && !s.eigenvalues.empty()) {
    std::ostringstream m;
    if (s.jammed)
      m << "stable: the symmetric part of K has no zero or negative eigenvalue beyond the 3 translations";
    else if (s.negative_modes > 0)
      m << "NOT certified stable: " << s.negative_modes
        << " negative eigenvalue(s) of the symmetric part of K (motions along which the contacts release work)";
    else
      m << "NOT certified stable: " << (s.zero_modes_lower_bound ? "at least " : "") << s.zero_modes
        << " zero mode(s) of the symmetric part of K beyond the 3 translations (free spins or floppy motions)";
    m << " (lowest " << s.eigenvalues.size() << ", lambda_1 = " << Fmt("%.4g", s.eigenvalues.front())
      << " N/m = " << Fmt("%.3g", s.eigenvalues.front() / s.mean_diagonal) << " of the mean diagonal)";
    if (s.free_spins > 0)
      m << "; " << s.free_spins << " free spin(s) pinned beforehand (zero modes, not instabilities)";
    s.message = m.str();
  }
  s.wall_seconds = Since(t_start);
  return s;
}

}  // namespace jampack
