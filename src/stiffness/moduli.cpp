#include "jampack/stiffness/moduli.h"
#include "stiffness_internal.h"

#include "jampack/core/error.h"
#include "jampack/neighbor/verlet_list.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

namespace jampack {
namespace {

// One factorisation back end: factorise upper + shift I, then solve.
class Factorizer {
 public:
  virtual ~Factorizer() = default;
  // True if positive definite; *pivot_ratio = smallest / largest pivot (0 if not).
  virtual bool Factor(const SparseMatrix& upper, double shift, double* pivot_ratio) = 0;
  virtual Eigen::MatrixXd Solve(const Eigen::MatrixXd& b) = 0;
  virtual CholeskyInfo Info() const { return {}; }
  virtual std::string Describe() const = 0;
  virtual SparseCholesky* Cholmod() { return nullptr; }  // the CHOLMOD factor, if this is one
};

class CholmodFactorizer : public Factorizer {
 public:
  bool Factor(const SparseMatrix& upper, double shift, double* ratio) override {
    const bool ok = chol_.Factorize(upper, shift);
    *ratio = ok ? chol_.info().pivot_ratio : 0.0;
    return ok;
  }
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& b) override { return chol_.Solve(b); }
  CholeskyInfo Info() const override { return chol_.info(); }
  std::string Describe() const override {
    const CholeskyInfo& i = chol_.info();
    return std::string("cholmod ") + (i.supernodal ? "supernodal" : "simplicial") + ", " + i.ordering +
           (i.blas.empty() ? "" : ", " + i.blas);
  }
  SparseCholesky* Cholmod() override { return &chol_; }

 private:
  SparseCholesky chol_;
};

class EigenLdltFactorizer : public Factorizer {
 public:
  bool Factor(const SparseMatrix& upper, double shift, double* ratio) override {
    ldlt_.setShift(shift);
    ldlt_.compute(upper);
    *ratio = 0.0;
    if (ldlt_.info() != Eigen::Success) return false;
    const Eigen::VectorXd d = ldlt_.vectorD();
    if (d.size() == 0) return true;
    if (!(d.minCoeff() > 0.0)) return false;
    *ratio = d.minCoeff() / d.maxCoeff();
    nnz_ = static_cast<double>(ldlt_.matrixL().nestedExpression().nonZeros()) + static_cast<double>(d.size());
    return true;
  }
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& b) override { return ldlt_.solve(b); }
  CholeskyInfo Info() const override {
    CholeskyInfo i;
    i.factor_nonzeros = nnz_;
    i.ordering = "amd";
    return i;
  }
  std::string Describe() const override { return "eigen SimplicialLDLT, amd"; }

 private:
  Eigen::SimplicialLDLT<SparseMatrix, Eigen::Upper, Eigen::AMDOrdering<std::int64_t>> ldlt_;
  double nnz_ = 0.0;
};

class DenseFactorizer : public Factorizer {
 public:
  bool Factor(const SparseMatrix& upper, double shift, double* ratio) override {
    if (upper.rows() > 20000) throw Error("moduli: the dense solver is for small systems (at most 20000 rows)");
    Eigen::MatrixXd a = FullFromUpper(upper).toDense();
    a.diagonal().array() += shift;
    ldlt_.compute(a);
    *ratio = 0.0;
    if (ldlt_.info() != Eigen::Success) return false;
    const Eigen::VectorXd d = ldlt_.vectorD();
    if (d.size() == 0) return true;
    if (!(d.minCoeff() > 0.0)) return false;
    *ratio = d.minCoeff() / d.maxCoeff();
    return true;
  }
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& b) override { return ldlt_.solve(b); }
  std::string Describe() const override { return "dense LDLT"; }

 private:
  Eigen::LDLT<Eigen::MatrixXd> ldlt_;
};

std::unique_ptr<Factorizer> MakeFactorizer(ModuliOptions::Solver s) {
  switch (s) {
    case ModuliOptions::Solver::kCholmod: return std::make_unique<CholmodFactorizer>();
    case ModuliOptions::Solver::kEigenLdlt: return std::make_unique<EigenLdltFactorizer>();
    case ModuliOptions::Solver::kDense: return std::make_unique<DenseFactorizer>();
    case ModuliOptions::Solver::kUmfpack:
      throw Error("moduli: the umfpack solver is for frictional states (the frictionless Hessian is symmetric: "
                  "use cholmod, eigen or dense)");
  }
  throw Error("moduli: unknown solver");
}

double Delta(int a, int b) { return a == b ? 1.0 : 0.0; }

}  // namespace

const char* SolverName(ModuliOptions::Solver s) {
  switch (s) {
    case ModuliOptions::Solver::kCholmod: return "cholmod";
    case ModuliOptions::Solver::kEigenLdlt: return "eigen-ldlt";
    case ModuliOptions::Solver::kDense: return "dense";
    case ModuliOptions::Solver::kUmfpack: return "umfpack";
  }
  return "unknown";
}

ModuliOptions::Solver SolverFromName(const std::string& name) {
  if (name == "cholmod") return ModuliOptions::Solver::kCholmod;
  if (name == "eigen") return ModuliOptions::Solver::kEigenLdlt;
  if (name == "dense") return ModuliOptions::Solver::kDense;
  if (name == "umfpack") return ModuliOptions::Solver::kUmfpack;
  throw Error("--solver '" + name + "': use cholmod, eigen, dense or umfpack (frictional states only)");
}

bool SameModuliResult(const ModuliOptions& a, const ModuliOptions& b) {
  return a.law == b.law && a.min_contacts == b.min_contacts && a.solver == b.solver &&
         a.regularization == b.regularization && a.rigidity_tolerance == b.rigidity_tolerance &&
         a.singular_pivot_ratio == b.singular_pivot_ratio;
}

bool ModuliOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  std::string lw;
  if (!law.IsValid(&lw))
    s << lw;
  else if (min_contacts < 0)
    s << "moduli: rattler threshold (minimum contacts) must be >= 0 (got " << min_contacts << ")";
  else if (!std::isfinite(max_residual) || !(max_residual > 0.0))
    s << "moduli: max residual must be finite and > 0 (got " << max_residual << ")";
  else if (!std::isfinite(regularization) || !(regularization > 0.0) || regularization >= 1.0)
    s << "moduli: regularization must be in (0, 1) (got " << regularization << ")";
  else if (!std::isfinite(rigidity_tolerance) || !(rigidity_tolerance > 0.0) || rigidity_tolerance >= 1.0)
    s << "moduli: rigidity tolerance must be in (0, 1) (got " << rigidity_tolerance << ")";
  else if (!std::isfinite(singular_pivot_ratio) || !(singular_pivot_ratio >= 0.0) || singular_pivot_ratio >= 1.0)
    s << "moduli: singular pivot ratio must be in [0, 1) (got " << singular_pivot_ratio << ")";
  else
    return true;
  if (why) *why = s.str();
  return false;
}

double IsotropicBulk(const Matrix6& c) { return c.topLeftCorner<3, 3>().sum() / 9.0; }

double IsotropicShear(const Matrix6& c) {
  const Matrix6 s = 0.5 * (c + c.transpose());
  return ((s(0, 0) + s(1, 1) + s(2, 2)) - (s(0, 1) + s(0, 2) + s(1, 2)) + 3.0 * (s(3, 3) + s(4, 4) + s(5, 5))) /
         15.0;
}

ShearComponents ShearModes(const Matrix6& c) {
  const Matrix6 s = 0.5 * (c + c.transpose());
  ShearComponents g;
  g.yz = s(3, 3);
  g.xz = s(4, 4);
  g.xy = s(5, 5);
  g.xx_yy = (s(0, 0) + s(1, 1) - 2.0 * s(0, 1)) / 4.0;
  g.yy_zz = (s(1, 1) + s(2, 2) - 2.0 * s(1, 2)) / 4.0;
  g.xx_zz = (s(0, 0) + s(2, 2) - 2.0 * s(0, 2)) / 4.0;
  return g;
}

Matrix6 MandelSymmetric(const Matrix6& c) {
  Vector6 w;
  w << 1.0, 1.0, 1.0, std::sqrt(2.0), std::sqrt(2.0), std::sqrt(2.0);
  const Matrix6 s = 0.5 * (c + c.transpose());
  return w.asDiagonal() * s * w.asDiagonal();
}

double ResidualForce(const std::vector<PairContact>& contacts, std::size_t n) {
  if (contacts.empty()) return 0.0;
  std::vector<Vec3> f(n, Vec3::Zero());
  double sum = 0.0;
  for (const PairContact& c : contacts) {
    if (c.i >= n || c.j >= n) throw Error("moduli: a contact names a particle beyond n");
    const Vec3 fj = (c.normal_force / c.branch.norm()) * c.branch - c.tangential;  // on j from i
    f[c.j] += fj;
    f[c.i] -= fj;
    sum += c.normal_force;
  }
  const double mean = sum / static_cast<double>(contacts.size());
  double mx = 0.0;
  for (const Vec3& v : f) mx = std::max(mx, v.norm());
  return mean > 0.0 ? mx / mean : 0.0;
}

std::vector<PairContact> ForceContacts(const Packing& packing, const ContactLaw& law) {
  std::string why;
  if (!packing.IsValid(&why)) throw Error("moduli: " + why);
  if (!law.IsValid(&why)) throw Error("moduli: " + why);
  VerletList list(0.05 * packing.MinRadius());
  list.Build(packing);
  return ComputeEnergy(packing, law, list, true).contacts;
}

ModuliSummary ComputeModuli(const ModuliOptions& options, const Packing& packing) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  const std::vector<PairContact> contacts = ForceContacts(packing, options.law);
  return ComputeModuliFromContacts(options, contacts, packing.size(), packing.box.Volume(),
                                   packing.PackingFraction());
}

void FinishModuliSummary(const ModuliOptions& options, double phi, const std::vector<std::string>& notes,
                         ModuliSummary& s) {
  // Averages, components, rigidity.
  s.bulk_affine = IsotropicBulk(s.c_affine);
  s.bulk = IsotropicBulk(s.c_relaxed);
  s.shear_affine = IsotropicShear(s.c_affine);
  s.shear = IsotropicShear(s.c_relaxed);
  s.shear_components = ShearModes(s.c_relaxed);
  s.shear_components_affine = ShearModes(s.c_affine);
  s.g_over_k = s.bulk != 0.0 ? s.shear / s.bulk : 0.0;
  s.g_over_k_affine = s.bulk_affine != 0.0 ? s.shear_affine / s.bulk_affine : 0.0;
  {
    Eigen::SelfAdjointEigenSolver<Matrix6> es(MandelSymmetric(s.c_relaxed), Eigen::EigenvaluesOnly);
    s.min_eigenvalue = es.eigenvalues().minCoeff();
    s.max_eigenvalue = es.eigenvalues().maxCoeff();
    s.rigid = s.max_eigenvalue > 0.0 && s.min_eigenvalue > options.rigidity_tolerance * s.max_eigenvalue;
  }
  if (options.law.kind == ContactLaw::kHertz && phi > 0.0 && s.pressure > 0.0) {
    const double g = options.law.material.shear_modulus, nu = options.law.material.poisson;
    const double z = s.z_nonrattler;
    s.emt_available = true;
    s.bulk_emt = std::cbrt(z * z * phi * phi * g * g * s.pressure / (18.0 * M_PI * M_PI * (1.0 - nu) * (1.0 - nu)));
    s.shear_emt = 0.6 * s.bulk_emt;
    s.shear_emt_noslip = 3.0 * (5.0 - 4.0 * nu) / (5.0 * (2.0 - nu)) * s.bulk_emt;
  }

  std::ostringstream m;
  if (s.rigid)
    m << "rigid";
  else
    m << "NOT rigid (a homogeneous strain costs no energy or lowers it: smallest eigenvalue of C "
      << Fmt("%.3g", s.min_eigenvalue) << " Pa)";
  if (s.frictional)
    m << (s.positive_definite ? "; stable (symmetric part of the stiffness matrix positive definite)"
                              : "; NOT certified stable (symmetric part of the stiffness matrix not positive definite)")
      << "; " << s.solver;
  else
    m << (s.positive_definite ? "; Hessian positive definite" : "; Hessian NOT positive definite") << "; " << s.solver;
  for (const std::string& note : notes) m << "; " << note;
  s.message = m.str();
}

ModuliSummary ComputeModuliFromContacts(const ModuliOptions& options, const std::vector<PairContact>& contacts,
                                        std::size_t n, double volume, double phi, std::unique_ptr<PinnedFactor>* keep) {
  const auto t_start = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (n == 0) throw Error("moduli: the packing has no particles");
  if (!std::isfinite(volume) || !(volume > 0.0)) throw Error("moduli: the cell volume must be finite and > 0 m^3");
  ModuliSummary s;
  s.n = n;
  s.volume = volume;
  s.phi = phi;
  s.contacts = contacts.size();
  s.solver = SolverName(options.solver);

  // Force balance first: the formulae below hold in equilibrium only.
  s.residual = ResidualForce(contacts, n);
  if (options.require_equilibrium && s.residual > options.max_residual) {
    std::ostringstream m;
    m << "moduli: the state is not in force balance: residual max|F_i|/<F_n> = " << s.residual
      << " is above the tolerance " << options.max_residual
      << " (minimise it first; the linear-response formulae assume equilibrium)";
    throw Error(m.str());
  }
  std::vector<std::string> notes;
  if (s.residual > options.max_residual) {
    std::ostringstream m;
    m << "WARNING not in force balance (residual " << Fmt("%.2e", s.residual) << "): moduli are approximate";
    notes.push_back(m.str());
  }

  // Assembly.
  auto t0 = Clock::now();
  StiffnessOptions so;
  so.min_contacts = options.min_contacts;
  so.pin_one_particle = true;
  StiffnessSystem sys = AssembleStiffness(contacts, n, so);  // (its Hessian moves to `keep` at the end)
  s.assembly_seconds = Since(t0);
  s.n_rattlers = sys.n_rattlers;
  s.n_nonrattlers = n - sys.n_rattlers;
  s.contacts_nonrattler = sys.kept.size();
  s.z_nonrattler = s.n_nonrattlers ? 2.0 * static_cast<double>(sys.kept.size()) / static_cast<double>(s.n_nonrattlers) : 0.0;
  s.pinned = sys.pinned;
  s.dofs = sys.dofs();
  s.hessian_nonzeros = sys.hessian.nonZeros();

  // Stresses, Born term and affine coefficients from the contacts.
  double mean_force = 0.0;
  for (const PairContact& c : contacts) {
    const double r = c.branch.norm();
    s.stress += (c.normal_force / r) * c.branch * c.branch.transpose();
    mean_force += c.normal_force;
  }
  s.stress /= volume;
  s.pressure = s.stress.trace() / 3.0;
  if (!contacts.empty()) mean_force /= static_cast<double>(contacts.size());
  {
    std::vector<char> kept(contacts.size(), 0);
    for (std::size_t c : sys.kept) kept[c] = 1;
    double removed = 0.0;
    for (std::size_t c = 0; c < contacts.size(); ++c)
      if (!kept[c]) removed = std::max(removed, contacts[c].normal_force);
    s.removed_force = mean_force > 0.0 ? removed / mean_force : 0.0;
  }
  for (std::size_t c : sys.kept) {
    const PairContact& pc = contacts[c];
    const double r = pc.branch.norm();
    const Vec3 nv = pc.branch / r;
    s.stress_kept += (pc.normal_force * r) * nv * nv.transpose();
    const double w = (pc.stiffness + pc.normal_force / r) * r * r;
    Vector6 q;  // n_i n_j in Voigt order
    for (int a = 0; a < 6; ++a) {
      int i, j;
      VoigtPair(a, &i, &j);
      q[a] = nv[i] * nv[j];
    }
    s.c_born += w * q * q.transpose();
  }
  s.stress_kept /= volume;
  s.c_born /= volume;
  const Mat3 tension = -s.stress_kept;
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 6; ++b) {
      int i, j, k, l;
      VoigtPair(a, &i, &j);
      VoigtPair(b, &k, &l);
      const double pre = 0.5 * (Delta(i, k) * tension(j, l) + Delta(i, l) * tension(j, k) +
                                Delta(j, k) * tension(i, l) + Delta(j, l) * tension(i, k)) -
                         tension(i, j) * Delta(k, l);
      s.c_affine(a, b) = s.c_born(a, b) + pre;
    }

  // Non-affine relaxation: X = H^-1 Xi, correction (1/V) Xi^T X.
  Matrix6 correction = Matrix6::Zero();
  if (sys.dofs() > 0) {
    std::unique_ptr<Factorizer> f = MakeFactorizer(options.solver);
    t0 = Clock::now();
    double ratio = 0.0;
    bool ok = f->Factor(sys.hessian, 0.0, &ratio);
    if (ok && ratio < options.singular_pivot_ratio) ok = false;
    s.positive_definite = ok;
    if (!ok) {
      const double mean_diag = sys.hessian.diagonal().mean();
      s.shift = options.regularization * mean_diag;
      s.regularized = true;
      const bool ok2 = f->Factor(sys.hessian, s.shift, &ratio);
      if (!ok2) {
        std::ostringstream m;
        m << "moduli: the Hessian is not positive semi-definite (factorisation of H + " << s.shift
          << " N/m I failed): the state is not a stable energy minimum";
        throw Error(m.str());
      }
      std::ostringstream m;
      m << "Hessian singular beyond the 3 translations (zero modes): regularised solve with H + "
        << Fmt("%.3g", s.shift) << " N/m I";
      notes.push_back(m.str());
    }
    s.factor_seconds = Since(t0);
    t0 = Clock::now();
    const Eigen::MatrixXd x = f->Solve(sys.xi);
    s.solve_seconds = Since(t0);
    s.factor = f->Info();
    s.solver = f->Describe();
    correction = (sys.xi.transpose() * x) / volume;
    correction = 0.5 * (correction + correction.transpose()).eval();
    if (keep && ok && f->Cholmod())
      *keep = KeepPinnedFactor(std::move(*f->Cholmod()), std::move(sys.hessian), sys.rattler, sys.pinned, 3);
  } else {
    s.positive_definite = false;
    notes.push_back("no rigid network: every particle is a rattler");
  }
  s.c_relaxed = s.c_affine - correction;

  FinishModuliSummary(options, phi, notes, s);
  s.wall_seconds = Since(t_start);
  return s;
}

std::string ModuliSummary::BriefReport() const {
  std::ostringstream s;
  s << "moduli: K = " << Fmt("%.6g", bulk) << " Pa (affine " << Fmt("%.6g", bulk_affine) << "), G = "
    << Fmt("%.6g", shear) << " Pa (affine " << Fmt("%.6g", shear_affine) << "), G/K = " << Fmt("%.4g", g_over_k)
    << ", p = " << Fmt("%.6g", pressure) << " Pa, N' = " << n_nonrattlers << ", Z' = " << Fmt("%.4f", z_nonrattler)
    << "; " << message << "; " << Fmt("%.3g", wall_seconds) << " s";
  return s.str();
}

RigidityOnset FindRigidityOnset(const std::vector<ModuliSummary>& moduli) {
  RigidityOnset r;
  r.steps = moduli.size();
  std::size_t onset = moduli.size();
  for (std::size_t k = moduli.size(); k-- > 0;) {
    if (!(moduli[k].shear > 1e-8 * moduli[k].shear_affine)) break;
    onset = k;
  }
  for (const ModuliSummary& m : moduli) r.rigid_steps += m.rigid ? 1 : 0;
  r.found = onset < moduli.size();
  r.onset_step = onset;
  return r;
}

nlohmann::json RigidityOnsetJson(const RigidityOnset& r, const std::vector<double>& phi,
                                 const std::vector<double>& pressure) {
  nlohmann::json mj;
  mj["steps"] = r.steps;
  mj["rigid_steps"] = r.rigid_steps;
  mj["rule"] = "first step from which every later step has G > 1e-8 G_affine";
  if (r.found) {
    mj["onset_step"] = r.onset_step;
    mj["onset_phi"] = phi.at(r.onset_step);
    mj["onset_pressure"] = pressure.at(r.onset_step);
  } else {
    mj["onset_step"] = nullptr;
  }
  return mj;
}

nlohmann::json RigidityOnsetJson(const std::vector<ModuliSummary>& moduli, const std::vector<double>& phi,
                                 const std::vector<double>& pressure) {
  return RigidityOnsetJson(FindRigidityOnset(moduli), phi, pressure);
}

namespace {

nlohmann::json MatrixJson(const Matrix6& m) {
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < 6; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 6; ++c) row.push_back(m(r, c));
    a.push_back(row);
  }
  return a;
}

nlohmann::json ShearComponentsJson(const ShearComponents& g) {
  return {{"yz", g.yz}, {"xz", g.xz}, {"xy", g.xy}, {"xx_yy", g.xx_yy}, {"yy_zz", g.yy_zz}, {"xx_zz", g.xx_zz}};
}

}  // namespace

nlohmann::json ModuliSummaryJson(const ModuliSummary& s) {
  nlohmann::json j;
  j["n"] = s.n;
  j["n_rattlers"] = s.n_rattlers;
  j["n_nonrattlers"] = s.n_nonrattlers;
  j["contacts"] = s.contacts;
  j["contacts_nonrattler"] = s.contacts_nonrattler;
  j["z_nonrattler"] = s.z_nonrattler;
  j["pinned"] = s.pinned;
  j["volume_m3"] = s.volume;
  j["phi"] = s.phi;
  j["pressure"] = s.pressure;
  nlohmann::json sig = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) sig.push_back({s.stress(r, 0), s.stress(r, 1), s.stress(r, 2)});
  j["sigma"] = sig;
  j["residual_force"] = s.residual;
  j["removed_force"] = s.removed_force;
  j["dofs"] = s.dofs;
  j["hessian_nonzeros"] = s.hessian_nonzeros;
  j["factor_nonzeros"] = s.factor.factor_nonzeros;
  j["factor_flops"] = s.factor.flops;
  j["factor_peak_memory_bytes"] = s.factor.peak_memory_bytes;
  j["solver"] = s.solver;
  if (s.frictional) {
    j["solve_iterations"] = s.solve_iterations;
    j["free_spins"] = s.free_spins;
    j["solve_residual"] = s.solve_residual;
  }
  j["positive_definite"] = s.positive_definite;
  j["regularized"] = s.regularized;
  j["shift_n_per_m"] = s.shift;
  j["voigt_order"] = {"xx", "yy", "zz", "yz", "xz", "xy"};
  j["c_affine"] = MatrixJson(s.c_affine);
  j["c_relaxed"] = MatrixJson(s.c_relaxed);
  j["c_born"] = MatrixJson(s.c_born);
  j["bulk_affine"] = s.bulk_affine;
  j["bulk"] = s.bulk;
  j["shear_affine"] = s.shear_affine;
  j["shear"] = s.shear;
  j["shear_components"] = ShearComponentsJson(s.shear_components);
  j["shear_components_affine"] = ShearComponentsJson(s.shear_components_affine);
  j["g_over_k"] = s.g_over_k;
  j["g_over_k_affine"] = s.g_over_k_affine;
  if (s.emt_available) {
    j["emt"] = {{"bulk", s.bulk_emt}, {"shear_frictionless", s.shear_emt}, {"shear_noslip", s.shear_emt_noslip}};
  } else {
    j["emt"] = nullptr;
  }
  j["frictional"] = s.frictional;
  if (s.frictional) {
    j["friction"] = s.friction;
    j["sliding"] = s.sliding;
    j["rotations"] = s.rotations;
    j["stable"] = s.positive_definite;
    j["z_iso_generalised"] = s.z_iso_generalised;
  }
  j["rigid"] = s.rigid;
  j["min_eigenvalue"] = s.min_eigenvalue;
  j["max_eigenvalue"] = s.max_eigenvalue;
  j["assembly_seconds"] = s.assembly_seconds;
  j["factor_seconds"] = s.factor_seconds;
  j["solve_seconds"] = s.solve_seconds;
  j["wall_seconds"] = s.wall_seconds;
  j["message"] = s.message;
  return j;
}

}  // namespace jampack
