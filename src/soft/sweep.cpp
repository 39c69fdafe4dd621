#include "jampack/soft/sweep.h"

#include "jampack/core/error.h"
#include "jampack/io/atomic_file.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

namespace jampack {
namespace {

bool CheckLadder(const std::vector<double>& v, const char* name, std::string* why) {
  for (std::size_t k = 0; k < v.size(); ++k) {
    std::ostringstream s;
    if (!std::isfinite(v[k]) || !(v[k] > 0.0))
      s << "sweep: " << name << "[" << k << "] must be finite and > 0 (got " << v[k] << ")";
    else if (k > 0 && !(v[k] > v[k - 1]))
      s << "sweep: " << name << " must be strictly increasing (" << name << "[" << k - 1
        << "] = " << v[k - 1] << ", " << name << "[" << k << "] = " << v[k] << ")";
    if (!s.str().empty()) {
      if (why) *why = s.str();
      return false;
    }
  }
  return true;
}

SweepRow MakeRow(int step, double target, const CompressionSummary& s) {
  SweepRow r;
  r.step = step;
  r.target = target;
  r.phi = s.phi;
  r.pressure = s.pressure;
  r.sigma_xx = s.stress(0, 0);
  r.sigma_yy = s.stress(1, 1);
  r.sigma_zz = s.stress(2, 2);
  r.z_mean = s.z_mean;
  r.z_nonrattler = s.z_nonrattler;
  r.rattler_fraction = s.rattler_fraction;
  r.energy = s.energy;
  r.residual = s.residual;
  r.isostatic_excess = s.isostatic_excess;
  r.nonrattlers = s.nonrattlers;
  r.iterations = s.iterations;
  return r;
}

}  // namespace

std::vector<double> LogSpaced(double a, double b, int n) {
  if (!std::isfinite(a) || !std::isfinite(b) || !(a > 0.0) || !(b > a) || n < 2) {
    std::ostringstream s;
    s << "LogSpaced needs 0 < a < b (finite) and n >= 2 (got a = " << a << ", b = " << b
      << ", n = " << n << ")";
    throw Error(s.str());
  }
  std::vector<double> v(n);
  const double la = std::log(a), lb = std::log(b);
  for (int k = 0; k < n; ++k) v[k] = std::exp(la + (lb - la) * k / (n - 1));
  v.front() = a;
  v.back() = b;
  return v;
}

bool SweepOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (target_pressures.empty() == delta_phi.empty())
    return fail(target_pressures.empty()
                    ? "sweep: empty ladder (give target pressures or delta-phi values)"
                    : "sweep: give either target pressures or delta-phi values, not both");
  if (!CheckLadder(target_pressures, "target_pressures", why)) return false;
  if (!CheckLadder(delta_phi, "delta_phi", why)) return false;
  if (!std::isfinite(relative_tolerance) || !(relative_tolerance > 0.0))
    return fail("sweep: relative tolerance must be finite and > 0");
  if (!std::isfinite(max_step) || !(max_step > 0.0))
    return fail("sweep: max step must be finite and > 0");
  if (max_minimizations < 1) return fail("sweep: max minimizations must be >= 1");
  if (fit.bootstrap < 0) return fail("sweep: fit bootstrap must be >= 0");
  if (!std::isnan(phi_c) && !(phi_c > 0.0 && phi_c < kMaxProtocolPhi)) {
    std::ostringstream m;
    m << "sweep: phi_c must be in (0, " << kMaxProtocolPhi << ") or unset (got " << phi_c << ")";
    return fail(m.str());
  }
  return true;
}

namespace {
// Row b does not continue the branch of row a: its p or phi did not increase.
bool LeavesBranch(const SweepRow& a, const SweepRow& b) { return !(b.pressure > a.pressure) || !(b.phi > a.phi); }
}  // namespace

std::size_t ContinuousBranch(const std::vector<SweepRow>& rows, std::size_t* drops) {
  std::size_t end = rows.size(), n = 0;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    if (LeavesBranch(rows[k - 1], rows[k])) {
      ++n;
      if (end == rows.size()) end = k;
    }
  }
  if (drops) *drops = n;
  return end;
}

SweepSummary RunSweep(const SweepOptions& options, State& start, const SweepCallback& callback,
                      Reporter* reporter) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  SweepSummary out;
  out.pressure_ladder = !options.target_pressures.empty();
  const std::vector<double>& ladder =
      out.pressure_ladder ? options.target_pressures : options.delta_phi;
  const double phi0 = start.packing.PackingFraction();
  const bool have_phi_c = !std::isnan(options.phi_c);
  const double phi_ref = have_phi_c ? options.phi_c : phi0;
  if (!out.pressure_ladder && phi_ref + ladder.front() < phi0 * (1.0 - 1e-12)) {
    std::ostringstream m;
    m << "sweep: the first target phi_c + delta_phi = " << phi_ref + ladder.front()
      << " is below the starting packing fraction " << phi0
      << " (start from a packing at or below phi_c + delta_phi[0])";
    throw Error(m.str());
  }
  out.termination = Termination::kConverged;
  auto Step = [&](std::size_t k, const MinimizerOptions& minimizer, double max_step, State& state,
                  double* target) {
    if (out.pressure_ladder) {
      CompressToPressureOptions o;
      o.target_pressure = *target = ladder[k];
      o.relative_tolerance = options.relative_tolerance;
      o.max_step = max_step;
      o.max_minimizations = options.max_minimizations;
      o.law = options.law;
      o.minimizer = minimizer;
      o.refuse_large_input_overlap = k == 0;
      return CompressToPressure(o, state, reporter);
    }
    CompressToPhiOptions o;
    o.target_phi = *target = phi_ref + ladder[k];
    o.max_step = max_step;
    o.law = options.law;
    o.minimizer = minimizer;
    o.refuse_large_input_overlap = k == 0;
    return CompressToPhi(o, state, reporter);
  };
  const bool may_retry =
      options.retry_drops_with_fire && options.minimizer.method != MinimizerOptions::Method::kFire;
  for (std::size_t k = 0; k < ladder.size(); ++k) {
    double target = 0.0;
    State before;
    if (may_retry && k > 0) before = start;
    CompressionSummary s = Step(k, options.minimizer, options.max_step, start, &target);
    SweepRow row = MakeRow(static_cast<int>(k), target, s);
    auto drop = [&](const SweepRow& r) { return LeavesBranch(out.rows.back(), r); };
    if (may_retry && k > 0 && s.termination == Termination::kConverged && drop(row)) {
      // The minimiser's path left the branch (a stress drop or an unjamming): redo the step
      // from the previous state in ten affine substeps, each minimised along FIRE's
      // damped-dynamics path (closer to the landscape's descent than L-BFGS's long steps), and
      // keep it if it stays on the branch.
      MinimizerOptions fire = options.minimizer;
      fire.method = MinimizerOptions::Method::kFire;
      const double rung = out.pressure_ladder ? std::abs(row.phi - out.rows.back().phi)
                                              : ladder[k] - ladder[k - 1];
      const double substep = std::min(options.max_step, std::max(rung / 10.0, 1e-9));
      CompressionSummary f = Step(k, fire, substep, before, &target);
      SweepRow frow = MakeRow(static_cast<int>(k), target, f);
      frow.iterations += row.iterations;
      if (f.termination == Termination::kConverged && !drop(frow)) {
        frow.fire_retry = true;
        ++out.fire_retries;
        start = std::move(before);
        s = std::move(f);
        row = frow;
      }
    }
    out.rows.push_back(row);
    if (callback) callback(start, s);
    if (s.termination != Termination::kConverged) {
      std::ostringstream m;
      m << "sweep stopped at step " << k << " (target " << target << "): "
        << TerminationName(s.termination) << ": " << s.message;
      out.termination = s.termination;
      out.message = m.str();
      break;
    }
  }
  if (out.termination == Termination::kConverged) {
    std::ostringstream m;
    m << "sweep: " << out.rows.size() << " steps converged";
    out.message = m.str();
  }

  // The continuous compression branch: rows up to (not including) the first whose p or phi
  // does not increase (a rearrangement that released stress, or an unjamming).
  out.branch_rows = ContinuousBranch(out.rows, &out.stress_drops);
  const std::vector<SweepRow> branch(out.rows.begin(), out.rows.begin() + out.branch_rows);
  std::vector<double> phi, p;
  for (const SweepRow& r : branch)
    if (r.pressure > 0.0) {
      phi.push_back(r.phi);
      p.push_back(r.pressure);
    }
  auto TryFit = [&](const char* what, const std::vector<double>& x, const std::vector<double>& y,
                    double fixed_xc, PowerLawFit* fit, std::string* message) {
    std::ostringstream m;
    if (x.size() < 3) {
      m << what << " fit skipped: " << x.size() << " usable rows (need 3)";
      *message = m.str();
      return false;
    }
    try {
      *fit = std::isnan(fixed_xc) ? FitPowerLaw(x, y, options.fit)
                                  : FitPowerLawFixedXc(x, y, fixed_xc, options.fit);
    } catch (const Error& e) {
      *message = std::string(what) + " fit failed: " + e.what();
      return false;
    }
    m << what << ": exponent " << fit->b << " +- " << fit->b_error << ", phi_c = " << fit->x_c;
    if (fit->x_c_fixed) m << " (fixed)";
    else m << " +- " << fit->x_c_error << (fit->at_bound ? " (at the edge of the search range)" : "");
    m << ", prefactor " << fit->A << ", rms log residual " << fit->rms_log_residual;
    *message = m.str();
    return true;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.fit_ok = TryFit("p = A (phi - phi_c)^beta", phi, p, nan, &out.fit, &out.fit_message);
  if (have_phi_c)
    out.fit_fixed_ok = TryFit("p = A (phi - phi_c)^beta", phi, p, options.phi_c, &out.fit_fixed,
                              &out.fit_fixed_message);
  const double zc_phi = have_phi_c ? options.phi_c : (out.fit_ok ? out.fit.x_c : nan);
  if (!std::isnan(zc_phi)) {
    std::vector<double> zx, zy;
    for (const SweepRow& r : branch)
      if (r.isostatic_excess > 0 && r.nonrattlers > 0 && r.phi > zc_phi) {
        zx.push_back(r.phi);
        zy.push_back(2.0 * static_cast<double>(r.isostatic_excess) / static_cast<double>(r.nonrattlers));
      }
    out.z_fit_ok = TryFit("Z' - Z_iso = A (phi - phi_c)^theta", zx, zy, zc_phi, &out.z_fit,
                          &out.z_fit_message);
  } else {
    out.z_fit_message = "Z fit skipped: no phi_c (neither given nor fitted)";
  }
  out.wall_seconds =
      Since(t0);
  return out;
}

void WriteSweepCsv(const std::vector<SweepRow>& rows, const std::string& path,
                   const std::string& header_comment) {
  WriteFileAtomic(path, [&](std::ostream& os) {
    if (!header_comment.empty()) {
      std::istringstream in(header_comment);
      std::string line;
      while (std::getline(in, line)) os << "# " << line << "\n";
    }
    os << "# units: step [-], target [Pa] (pressure ladder) or [-] (phi ladder), phi [-], "
          "p [Pa], sigma_xx [Pa], sigma_yy [Pa], sigma_zz [Pa] (compressive positive), "
          "z_mean [-], z_nonrattler [-], rattler_fraction [-], energy [J], "
          "residual [-] (max |F_i| / <F_n>), isostatic_excess [-] (N_c - [3 (N' - 1) + 1]), "
          "nonrattlers [-] (N')\n";
    os << "step,target,phi,p,sigma_xx,sigma_yy,sigma_zz,z_mean,z_nonrattler,rattler_fraction,"
          "energy,residual,isostatic_excess,nonrattlers\n";
    os.precision(std::numeric_limits<double>::max_digits10);
    for (const SweepRow& r : rows)
      os << r.step << "," << r.target << "," << r.phi << "," << r.pressure << "," << r.sigma_xx
         << "," << r.sigma_yy << "," << r.sigma_zz << "," << r.z_mean << "," << r.z_nonrattler
         << "," << r.rattler_fraction << "," << r.energy << "," << r.residual << "," << r.isostatic_excess << ","
         << r.nonrattlers << "\n";
  });
}

nlohmann::json SweepRowJson(const SweepRow& r) {
  return {{"step", r.step},
          {"target", r.target},
          {"phi", r.phi},
          {"pressure", r.pressure},
          {"sigma", {r.sigma_xx, r.sigma_yy, r.sigma_zz}},
          {"z_mean", r.z_mean},
          {"z_nonrattler", r.z_nonrattler},
          {"rattler_fraction", r.rattler_fraction},
          {"energy", r.energy},
          {"residual_force", r.residual},
          {"isostatic_excess", r.isostatic_excess},
          {"nonrattlers", r.nonrattlers},
          {"iterations", r.iterations},
          {"fire_retry", r.fire_retry}};
}

}  // namespace jampack
