#include "jampack/stiffness/modes.h"

#include "stiffness_internal.h"

#include "jampack/core/error.h"
#include "jampack/stiffness/hessian.h"
#include "jampack/stiffness/moduli.h"  // ForceContacts

#include <Eigen/Eigenvalues>
#include <Spectra/SymEigsShiftSolver.h>
#include <Spectra/Util/SimpleRandom.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <sstream>

namespace jampack {
namespace {

// P x: removes the three rigid translations (the mean of each Cartesian component over the
// particles) from a vector of dofs = stride N' unknowns, particle i's translation at
// stride i + (0, 1, 2) (stride 3: translations only; 6: translations and rotations).
void ProjectOutTranslations(double* x, Eigen::Index dofs, int stride) {
  const Eigen::Index np = dofs / stride;
  if (np == 0) return;
  for (int a = 0; a < 3; ++a) {
    double mean = 0.0;
    for (Eigen::Index i = 0; i < np; ++i) mean += x[stride * i + a];
    mean /= static_cast<double>(np);
    for (Eigen::Index i = 0; i < np; ++i) x[stride * i + a] -= mean;
  }
}

// Spectra's matrix operation for the shift-invert mode: y = P (H - sigma I)^-1 P x with the
// factor of H - sigma I made beforehand by CHOLMOD (set_shift only checks that Spectra's sigma
// is the factorised one). With pinned_row >= 0 the factor is of H with the three rows and
// columns from pinned_row removed (PinnedFactor, sigma = 0): the solve drops those rows and puts
// zeros back, y = P E (reduced H)^-1 R P x = P H^+ P x.
class ProjectedShiftInvert {
 public:
  using Scalar = double;
  ProjectedShiftInvert(const SparseCholesky& chol, Eigen::Index n, int stride, double sigma,
                       Eigen::Index pinned_row = -1)
      : chol_(chol), n_(n), stride_(stride), sigma_(sigma), pinned_(pinned_row) {}
  Eigen::Index rows() const { return n_; }
  Eigen::Index cols() const { return n_; }
  void set_shift(const Scalar& sigma) {
    if (sigma != sigma_) throw Error("modes: internal: Spectra's shift differs from the factorised one");
  }
  void perform_op(const Scalar* x_in, Scalar* y_out) const {
    Eigen::MatrixXd b = Eigen::Map<const Eigen::VectorXd>(x_in, n_);
    ProjectOutTranslations(b.data(), n_, stride_);
    if (pinned_ < 0) {
      const Eigen::MatrixXd y = chol_.Solve(b);
      std::copy(y.data(), y.data() + n_, y_out);
    } else {
      const Eigen::Index p = pinned_;
      Eigen::MatrixXd r(n_ - 3, 1);
      r.col(0) << b.col(0).head(p), b.col(0).tail(n_ - p - 3);
      const Eigen::MatrixXd y = chol_.Solve(r);
      std::copy(y.data(), y.data() + p, y_out);
      std::fill(y_out + p, y_out + p + 3, 0.0);
      std::copy(y.data() + p, y.data() + (n_ - 3), y_out + p + 3);
    }
    ProjectOutTranslations(y_out, n_, stride_);
  }

 private:
  const SparseCholesky& chol_;
  Eigen::Index n_;
  int stride_;
  double sigma_;
  Eigen::Index pinned_;
};

int KrylovDimension(const LowestModesOptions& o, int nev) {
  if (o.krylov_dimension > 0) return std::max(o.krylov_dimension, nev + 1);
  return std::max(2 * nev + 1, nev + 20);
}

}  // namespace

bool LowestModesOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (k < 1)
    s << "modes: the number of eigenvalues k must be >= 1 (got " << k << ")";
  else if (!std::isfinite(zero_tolerance) || !(zero_tolerance > 0.0) || zero_tolerance >= 1.0)
    s << "modes: the zero-mode tolerance must be in (0, 1) (got " << zero_tolerance << ")";
  else if (min_contacts < 0)
    s << "modes: rattler threshold (minimum contacts) must be >= 0 (got " << min_contacts << ")";
  else if (!std::isfinite(tolerance) || !(tolerance > 0.0) || tolerance >= 1.0)
    s << "modes: the eigenvalue tolerance must be in (0, 1) (got " << tolerance << ")";
  else if (max_restarts < 1)
    s << "modes: max restarts must be >= 1 (got " << max_restarts << ")";
  else if (krylov_dimension < 0 || (krylov_dimension > 0 && krylov_dimension <= k))
    s << "modes: the Krylov dimension must be 0 (automatic) or > k = " << k << " (got " << krylov_dimension << ")";
  else
    return true;
  if (why) *why = s.str();
  return false;
}

std::unique_ptr<PinnedFactor> KeepPinnedFactor(SparseCholesky chol, SparseMatrix upper,
                                               const std::vector<char>& rattler, std::size_t pinned, int stride) {
  if (pinned >= rattler.size() || rattler[pinned]) throw Error("modes: internal: the pinned grain is not kept");
  auto f = std::make_unique<PinnedFactor>();
  f->chol = std::move(chol);
  f->upper = std::move(upper);
  std::int64_t before = 0;  // kept grains before the pinned one
  for (std::size_t i = 0; i < pinned; ++i) before += rattler[i] ? 0 : 1;
  f->pinned_row = before * stride;
  return f;
}

LowestModesSummary LowestModesFromContacts(const LowestModesOptions& options, const std::vector<PairContact>& contacts,
                                           std::size_t n, const std::string& network, const PinnedFactor* reuse) {
  const auto t_start = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (n == 0) throw Error("modes: the packing has no particles");
  LowestModesSummary s;
  s.network = network;
  s.n = n;
  s.contacts = contacts.size();

  auto t0 = Clock::now();
  StiffnessOptions so;
  so.min_contacts = options.min_contacts;
  so.pin_one_particle = false;  // translations projected out below, not pinned
  const StiffnessSystem sys = AssembleStiffness(contacts, n, so);
  s.assembly_seconds = Since(t0);
  s.n_rattlers = sys.n_rattlers;
  s.n_nonrattlers = n - sys.n_rattlers;
  s.contacts_nonrattler = sys.kept.size();
  s.dofs = sys.dofs();
  {
    std::ostringstream r;
    if (options.min_contacts > 0)
      r << "removed recursively (fewer than " << options.min_contacts << " contacts): " << s.n_rattlers
        << " rattlers, their trivial zero modes not counted";
    else
      r << "kept (min_contacts 0): a rattler's free motions count as zero modes";
    s.rattlers = r.str();
  }
  LowestModesOfMatrix(options, sys.hessian, 3, s, reuse);
  s.wall_seconds = Since(t_start);
  return s;
}

void LowestModesOfMatrix(const LowestModesOptions& options, const SparseMatrix& upper, int stride,
                         LowestModesSummary& s, const PinnedFactor* reuse) {
  auto t0 = Clock::now();
  const Eigen::Index dofs = static_cast<Eigen::Index>(s.dofs);
  const Eigen::Index modes_available = dofs - 3;  // beyond the translations
  if (modes_available <= 0) {
    s.termination = Termination::kConverged;
    s.message = "no rigid network: every particle is a rattler (nothing to certify)";
    return;
  }
  s.mean_diagonal = upper.diagonal().mean();
  if (!(s.mean_diagonal > 0.0) || !std::isfinite(s.mean_diagonal)) {
    std::ostringstream m;
    m << "modes: the matrix's mean diagonal is " << s.mean_diagonal
      << " N/m (no stiff contact among the non-rattlers): nothing to certify";
    throw Error(m.str());
  }
  s.zero_threshold = options.zero_tolerance * s.mean_diagonal;
  const int nev = static_cast<int>(std::min<Eigen::Index>(options.k, modes_available));
  const int ncv_auto = KrylovDimension(options, nev);

  std::vector<double> lambda;
  if (ncv_auto > modes_available) {
    // Too small for Lanczos (the Krylov basis would fill the complement of the translations):
    // dense, with the translations moved above the spectrum by + c T T^T (H T = 0, so exact).
    t0 = Clock::now();
    Eigen::MatrixXd h = FullFromUpper(upper).toDense();
    const double c = 2.0 * h.cwiseAbs().rowwise().sum().maxCoeff() + 1.0;  // > Gershgorin bound
    const Eigen::Index np = dofs / stride;
    for (Eigen::Index i = 0; i < np; ++i)
      for (Eigen::Index j = 0; j < np; ++j)
        for (int a = 0; a < 3; ++a) h(stride * i + a, stride * j + a) += c / static_cast<double>(np);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(h, Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) throw Error("modes: dense eigenvalue solver failed");
    for (int i = 0; i < nev; ++i) lambda.push_back(es.eigenvalues()[i]);
    s.eigen_seconds = Since(t0);
    s.sigma = 0.0;
  } else {
    const Eigen::Index ncv = std::min<Eigen::Index>(ncv_auto, modes_available);
    auto lanczos = [&](ProjectedShiftInvert& op, double sigma) {
      lambda.clear();
      s.message.clear();
      try {
        Spectra::SymEigsShiftSolver<ProjectedShiftInvert> eigs(op, nev, ncv, sigma);
        // A deterministic start vector (Spectra's own fixed-seed generator), projected.
        Spectra::SimpleRandom<double> rng(0);
        Eigen::VectorXd v0 = rng.random_vec(dofs);
        ProjectOutTranslations(v0.data(), dofs, stride);
        eigs.init(v0.data());
        const Eigen::Index nconv =
            eigs.compute(Spectra::SortRule::LargestMagn, options.max_restarts, options.tolerance,
                         Spectra::SortRule::SmallestAlge);
        s.iterations = static_cast<long>(eigs.num_iterations());
        s.operations = static_cast<long>(eigs.num_operations());
        const Eigen::VectorXd ev = eigs.eigenvalues();
        for (Eigen::Index i = 0; i < ev.size(); ++i) lambda.push_back(ev[i]);
        if (eigs.info() != Spectra::CompInfo::Successful) {
          std::ostringstream m;
          m << "Lanczos did not converge: " << nconv << " of " << nev << " eigenvalues after " << s.iterations
            << " restarts (raise max_restarts or the Krylov dimension)";
          s.termination = Termination::kFailure;
          s.message = m.str();
        }
      } catch (const Error&) {
        throw;
      } catch (const std::exception& e) {
        throw Error(std::string("modes: Spectra failed: ") + e.what());
      }
    };
    // A factor of this same matrix with one grain pinned (the moduli's, positive definite) gives
    // P H^+ P: shift-invert at sigma = 0, no factorisation. Its results are kept only when every
    // eigenvalue found is well above the shift below (10 zero thresholds) and Lanczos converged:
    // there shift-invert at 0 and at sigma order and resolve the spectrum alike. A zero mode (or a
    // near one) is left to the shifted factorisation, made then, which keeps it finite.
    if (reuse && SameWithoutPinned(upper, reuse->upper, reuse->pinned_row)) {
      t0 = Clock::now();
      ProjectedShiftInvert op(reuse->chol, dofs, stride, 0.0, reuse->pinned_row);
      lanczos(op, 0.0);
      const bool clear = s.message.empty() && !lambda.empty() &&
                         *std::min_element(lambda.begin(), lambda.end()) > 10.0 * s.zero_threshold;
      s.eigen_seconds = Since(t0);
      if (clear) {
        s.factor = reuse->chol.info();
        s.factor_reused = true;
        s.factor_seconds = 0.0;
        s.sigma = 0.0;
      }
    }
    if (!s.factor_reused) {
      // Shift: sigma = -zero_tolerance * mean diagonal. H is positive semi-definite at a minimum, so
      // H - sigma I is positive definite even with zero modes: they sit at -sigma, ~1e7 x above the
      // round-off (~1e-15 of the diagonal) that could make a zero mode slightly negative. A shift
      // this small keeps the zero modes (nu = 1/|sigma|) within 1/zero_tolerance of the soft modes
      // (nu ~ 1/lambda), so their Lanczos round-off (~eps nu_max) stays below 1e-9 of the others.
      // If H - sigma I is not positive definite (an eigenvalue below sigma: not a minimum), sigma
      // moves down 100x at a time, at most to -(mean diagonal).
      SparseCholesky chol;
      t0 = Clock::now();
      double sigma = -s.zero_threshold;
      bool ok = false;
      for (;;) {
        ok = chol.Factorize(upper, -sigma);
        if (ok || -sigma >= s.mean_diagonal) break;
        sigma = std::max(100.0 * sigma, -s.mean_diagonal);
      }
      s.factor_seconds = Since(t0);
      s.factor = chol.info();
      s.sigma = sigma;
      if (!ok) {
        std::ostringstream m;
        m << "modes: H - sigma I is not positive definite even at sigma = -" << s.mean_diagonal
          << " N/m (the mean diagonal): the Hessian has eigenvalues far below zero (not an energy minimum)";
        throw Error(m.str());
      }
      t0 = Clock::now();
      ProjectedShiftInvert op(chol, dofs, stride, sigma);
      lanczos(op, sigma);
      s.eigen_seconds += Since(t0);
    }
  }
  std::sort(lambda.begin(), lambda.end());
  s.eigenvalues = lambda;
  for (double l : lambda) {
    if (std::abs(l) <= s.zero_threshold) ++s.zero_modes;
    if (l < -s.zero_threshold) ++s.negative_modes;
  }
  s.zero_modes_lower_bound = !lambda.empty() && lambda.back() <= s.zero_threshold &&
                             static_cast<Eigen::Index>(lambda.size()) < modes_available;
  if (s.message.empty()) {
    s.termination = Termination::kConverged;
    s.jammed = s.zero_modes == 0 && s.negative_modes == 0 && !lambda.empty();
    std::ostringstream m;
    if (s.jammed)
      m << "jammed: no zero or negative mode beyond the 3 translations";
    else if (s.negative_modes > 0)
      m << "NOT a minimum: " << s.negative_modes << " negative eigenvalue(s)";
    else
      m << "NOT jammed: " << (s.zero_modes_lower_bound ? "at least " : "") << s.zero_modes
        << " zero mode(s) beyond the 3 translations";
    m << " (lowest " << lambda.size() << ", lambda_1 = " << Fmt("%.4g", lambda.front()) << " N/m = "
      << Fmt("%.3g", lambda.front() / s.mean_diagonal) << " of the mean diagonal)";
    s.message = m.str();
  }
}

LowestModesSummary LowestModes(const LowestModesOptions& options, const Packing& packing, const ContactLaw& law) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (!packing.IsValid(&why)) throw Error("modes: " + why);
  if (!law.IsValid(&why)) throw Error("modes: " + why);
  const std::vector<PairContact> contacts = ForceContacts(packing, law);
  return LowestModesFromContacts(options, contacts, packing.size(),
                                 law.kind == ContactLaw::kHertz ? "contact law (hertz)" : "contact law (harmonic)");
}

LowestModesSummary LowestModesUnitSprings(const LowestModesOptions& options, const Packing& packing,
                                          const ContactNetworkOptions& network) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (!network.IsValid(&why)) throw Error("modes: " + why);
  if (!packing.IsValid(&why)) throw Error("modes: " + why);
  const ContactNetwork net = FindContacts(packing, network);
  std::vector<PairContact> contacts;
  contacts.reserve(net.pairs.size());
  for (const auto& [i, j] : net.pairs) {
    PairContact c;
    c.i = i;
    c.j = j;
    c.branch = packing.box.MinimumImage(packing.position[j] - packing.position[i]);
    c.normal_force = 0.0;  // no pre-stress
    c.stiffness = 1.0;     // unit spring [N/m]
    contacts.push_back(c);
  }
  return LowestModesFromContacts(options, contacts, packing.size(),
                                 "unit springs (gap tolerance " + Fmt("%.3g", network.gap_tolerance) + ")");
}

std::string LowestModesSummary::BriefReport() const {
  std::ostringstream s;
  s << "modes: " << network << ", " << eigenvalues.size() << " lowest of " << dofs << " dofs (N' = " << n_nonrattlers
    << "), zero modes " << (zero_modes_lower_bound ? ">= " : "") << zero_modes << ", negative " << negative_modes;
  if (!eigenvalues.empty())
    s << ", lambda = " << Fmt("%.4g", eigenvalues.front()) << " .. " << Fmt("%.4g", eigenvalues.back()) << " N/m";
  s << ", " << operations << " solves" << (factor_reused ? " (the moduli's factorisation)" : "") << "; " << message
    << "; " << Fmt("%.3g", wall_seconds) << " s";
  return s.str();
}

bool SpectrumOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (!std::isfinite(density) || !(density > 0.0))
    s << "spectrum: density must be finite and > 0 kg/m^3 (got " << density << ")";
  else if (min_contacts < 0)
    s << "spectrum: rattler threshold (minimum contacts) must be >= 0 (got " << min_contacts << ")";
  else if (max_dofs < 6)
    s << "spectrum: max dofs must be >= 6 (got " << max_dofs << ")";
  else if (bins < 4 || bins > 100000)
    s << "spectrum: bins must be in [4, 10^5] (got " << bins << ")";
  else
    return true;
  if (why) *why = s.str();
  return false;
}

VibrationalSpectrum ComputeVibrationalSpectrum(const SpectrumOptions& options, const std::vector<PairContact>& contacts,
                                               const std::vector<double>& radius) {
  const auto t0 = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  const std::size_t n = radius.size();
  if (n == 0) throw Error("spectrum: the packing has no particles");
  StiffnessOptions so;
  so.min_contacts = options.min_contacts;
  so.pin_one_particle = false;
  const StiffnessSystem sys = AssembleStiffness(contacts, n, so);
  VibrationalSpectrum out;
  out.n_nonrattlers = n - sys.n_rattlers;
  out.dofs = sys.dofs();
  out.z_nonrattler = out.n_nonrattlers ? 2.0 * static_cast<double>(sys.kept.size()) / out.n_nonrattlers : 0.0;
  if (out.dofs < 6) throw Error("spectrum: no rigid network (every particle is a rattler)");
  if (out.dofs > options.max_dofs) {
    std::ostringstream m;
    m << "spectrum: " << out.dofs << " degrees of freedom exceed the dense solver's limit " << options.max_dofs
      << " (3 N' with N' = " << out.n_nonrattlers << "; use the lowest modes for larger packings)";
    throw Error(m.str());
  }
  // M^-1/2 H M^-1/2, dense and full (the assembled matrix is its upper triangle).
  Eigen::VectorXd w(static_cast<Eigen::Index>(out.dofs));
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t b = sys.node_block[i];
    if (b < 0) continue;
    const double m = options.density * 4.0 / 3.0 * M_PI * radius[i] * radius[i] * radius[i];
    for (int k = 0; k < 3; ++k) w[3 * b + k] = 1.0 / std::sqrt(m);
  }
  Eigen::MatrixXd a = Eigen::MatrixXd(sys.hessian);  // upper triangle, then mirrored
  a.triangularView<Eigen::StrictlyLower>() = a.transpose();
  a = w.asDiagonal() * a * w.asDiagonal();
  const double trace = a.trace();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(a, Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) throw Error("spectrum: the dense eigensolver did not converge");
  std::vector<double> lam(es.eigenvalues().data(), es.eigenvalues().data() + es.eigenvalues().size());
  double sum = 0.0;
  for (double l : lam) sum += l;
  out.trace_check = trace > 0.0 ? std::fabs(sum - trace) / trace : 0.0;
  // Drop the three translations: the three eigenvalues nearest zero.
  std::vector<std::size_t> idx(lam.size());
  for (std::size_t k = 0; k < idx.size(); ++k) idx[k] = k;
  std::partial_sort(idx.begin(), idx.begin() + 3, idx.end(),
                    [&](std::size_t x, std::size_t y) { return std::fabs(lam[x]) < std::fabs(lam[y]); });
  std::vector<char> drop(lam.size(), 0);
  for (int k = 0; k < 3; ++k) drop[idx[k]] = 1;
  for (std::size_t k = 0; k < lam.size(); ++k) {
    if (drop[k]) continue;
    const double om = lam[k] >= 0.0 ? std::sqrt(lam[k]) : -std::sqrt(-lam[k]);
    if (lam[k] < 0.0) ++out.negative_modes;
    out.omega.push_back(om);
  }
  std::sort(out.omega.begin(), out.omega.end());
  out.omega_max = out.omega.empty() ? 0.0 : std::max(0.0, out.omega.back());
  const int nb = options.bins;
  out.bin_edges.resize(nb + 1);
  out.dos.assign(nb, 0.0);
  const double width = out.omega_max / nb;
  for (int k = 0; k <= nb; ++k) out.bin_edges[k] = width * k;
  if (width > 0.0) {
    for (double om : out.omega) {
      if (om < 0.0) continue;
      const int k = std::min(nb - 1, static_cast<int>(om / width));
      out.dos[k] += 1.0;
    }
    for (double& d : out.dos) d /= static_cast<double>(out.omega.size()) * width;
    // omega*: where D first reaches half its maximum (between bin centres).
    const double half = 0.5 * *std::max_element(out.dos.begin(), out.dos.end());
    for (int k = 0; k < nb; ++k) {
      if (out.dos[k] < half) continue;
      const double ck = (k + 0.5) * width;
      if (k == 0) {
        out.omega_star = ck;
      } else {
        const double cp = (k - 0.5) * width, dp = out.dos[k - 1];
        out.omega_star = cp + (half - dp) / (out.dos[k] - dp) * (ck - cp);
      }
      break;
    }
  }
  out.seconds = Since(t0);
  return out;
}

std::string VibrationalSpectrum::BriefReport() const {
  std::ostringstream s;
  s << "vibrational DOS: " << omega.size() << " modes of N' = " << n_nonrattlers << " non-rattlers (dense), omega "
    << Fmt("%.4g", omega.empty() ? 0.0 : omega.front()) << " .. " << Fmt("%.4g", omega_max) << " rad/s, omega* = "
    << Fmt("%.4g", omega_star) << " rad/s (half the maximum of D), " << negative_modes << " negative, sum rule "
    << Fmt("%.1e", trace_check) << "; " << Fmt("%.3g", seconds) << " s";
  return s.str();
}

nlohmann::json ModesJson(const LowestModesSummary& m) {
  nlohmann::json j;
  j["termination"] = TerminationName(m.termination);
  j["message"] = m.message;
  j["network"] = m.network;
  j["rattlers"] = m.rattlers;
  j["dofs"] = m.dofs;
  j["eigenvalues_n_per_m"] = m.eigenvalues;
  j["mean_diagonal_n_per_m"] = m.mean_diagonal;
  j["zero_threshold_n_per_m"] = m.zero_threshold;
  j["sigma_n_per_m"] = m.sigma;
  j["zero_modes"] = m.zero_modes;
  j["zero_modes_lower_bound"] = m.zero_modes_lower_bound;
  j["negative_modes"] = m.negative_modes;
  j["free_spins"] = m.free_spins;
  j["jammed"] = m.jammed;
  j["iterations"] = m.iterations;
  j["solves"] = m.operations;
  j["factor_reused"] = m.factor_reused;
  j["factor_seconds"] = m.factor_seconds;
  j["eigen_seconds"] = m.eigen_seconds;
  j["wall_seconds"] = m.wall_seconds;
  return j;
}

nlohmann::json SpectrumJson(const VibrationalSpectrum& v, double density) {
  return {{"modes", v.omega.size()},          {"omega_star_rad_s", v.omega_star},
          {"omega_max_rad_s", v.omega_max},     {"negative_modes", v.negative_modes},
          {"sum_rule_error", v.trace_check},    {"density_kg_m3", density}};
}

}  // namespace jampack
