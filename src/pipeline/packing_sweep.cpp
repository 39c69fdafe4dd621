#include "jampack/pipeline/packing_sweep.h"

#include "jampack/core/error.h"

#include <cmath>
#include <limits>

namespace jampack {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

bool PackingSweepOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why) *why = "packing sweep: " + w;
    return false;
  };
  if (n < 2) return fail("n must be >= 2 (got " + std::to_string(n) + ")");
  if (!(initial_phi > 0.0 && initial_phi <= 0.3)) return fail("initial_phi must be in (0, 0.3]");
  if (!(hard_sphere.growth_rate > 0.0)) return fail("the hard-sphere growth rate must be > 0");
  if (!(phi_tolerance > 0.0 && phi_tolerance <= 1e-2)) return fail("phi_tolerance must be in (0, 1e-2]");
  std::string w;
  if (!sweep.IsValid(&w)) return fail(w);
  return true;
}

double PackingSweepSummary::PhiC() const {
  if (jamming_point_located) return jamming_point.phi_c;
  return sweep.fit_ok ? sweep.fit.x_c : kNaN;
}
double PackingSweepSummary::Beta() const {
  return sweep.fit_fixed_ok ? sweep.fit_fixed.b : (sweep.fit_ok ? sweep.fit.b : kNaN);
}
double PackingSweepSummary::BetaError() const {
  return sweep.fit_fixed_ok ? sweep.fit_fixed.b_error : (sweep.fit_ok ? sweep.fit.b_error : kNaN);
}
double PackingSweepSummary::Theta() const { return sweep.z_fit_ok ? sweep.z_fit.b : kNaN; }
double PackingSweepSummary::ThetaError() const { return sweep.z_fit_ok ? sweep.z_fit.b_error : kNaN; }

PackingSweepSummary RunPackingSweep(const PackingSweepOptions& options, std::uint64_t seed, const State* input,
                                    const PackingSweepObserver& observer, Reporter* reporter) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  PackingSweepSummary out;
  out.seed = seed;

  State state;
  if (input) {
    state = *input;
  } else {
    HardSphereOptions ho = options.hard_sphere;
    ho.seed = seed;
    state = MakeRandomGas(options.sizes, options.n, options.initial_phi, seed);
    out.hard_sphere = RunHardSphere(ho, state, reporter);
    out.hard_sphere_run = true;
    if (observer.on_hard_sphere) observer.on_hard_sphere(state, out.hard_sphere);
    if (out.hard_sphere.termination != Termination::kConverged)
      throw Error("hard-sphere stage did not jam: " + out.hard_sphere.message);
  }
  out.n = state.packing.size();
  out.phi_start = state.packing.PackingFraction();

  SweepOptions so = options.sweep;
  so.fit.seed = seed;
  if (options.locate_jamming_point) {
    JammingPointOptions jo;
    jo.phi_tolerance = options.phi_tolerance;
    jo.law = so.law;
    jo.minimizer = so.minimizer;
    out.jamming_point = LocateJammingPoint(jo, state, reporter);
    if (out.jamming_point.termination != Termination::kConverged) {
      if (observer.on_jamming_point) observer.on_jamming_point(state, out.jamming_point, nullptr);
      throw Error("the jamming point was not located: " + out.jamming_point.message);
    }
    out.jamming_point_located = true;
    so.phi_c = out.jamming_point.phi_c;
    out.jammed_verdict = StateVerdict(state.packing, so.law, kNaN, options.cell_strains);
    if (observer.on_jamming_point) observer.on_jamming_point(state, out.jamming_point, &out.jammed_verdict);
  }

  ModuliOptions mod;
  mod.law = so.law;
  out.sweep = RunSweep(
      so, state,
      [&](const State& st, const CompressionSummary& c) {
        const ModuliSummary* m = nullptr;
        if (options.moduli && c.termination == Termination::kConverged) {
          out.moduli.push_back(ComputeModuli(mod, st.packing));
          m = &out.moduli.back();
        }
        if (observer.on_step) observer.on_step(out.steps, st, c, m);
        ++out.steps;
      },
      reporter);
  // RunSweep leaves `state` at the last step: its verdict (the stiffness test) once, at the end.
  if (out.steps > 0) out.final_verdict = StateVerdict(state.packing, so.law, kNaN, options.cell_strains);
  out.rigidity = FindRigidityOnset(out.moduli);
  return out;
}

nlohmann::json PackingSweepJson(const PackingSweepSummary& p) {
  const SweepSummary& s = p.sweep;
  nlohmann::json out;
  if (p.hard_sphere_run) {
    const HardSphereSummary& hs = p.hard_sphere;
    out["hard_sphere"] = {{"phi", hs.phi}, {"termination", TerminationName(hs.termination)},
                          {"verdict", hs.verdict}, {"events", hs.events}};
  }
  out["n"] = p.n;
  out["phi_start"] = p.phi_start;
  if (p.jamming_point_located) {
    out["jamming_point"] = JammingPointJson(p.jamming_point);
    out["jamming_point"]["verdict"] = p.jammed_verdict.line;
    out["jamming_point"]["jammed"] = p.jammed_verdict.jammed;
  }
  if (p.steps > 0) AddVerdict(out, p.final_verdict);
  out["termination"] = TerminationName(s.termination);
  out["message"] = s.message;
  out["ladder"] = s.pressure_ladder ? "pressure" : "delta_phi";
  out["branch_rows"] = s.branch_rows;    // rows used by the fits (continuous branch)
  out["stress_drops"] = s.stress_drops;  // rearrangements that released stress
  out["fire_retries"] = s.fire_retries;  // steps redone with FIRE that stayed on the branch
  out["fit_p_free"] = PowerLawFitJson(s.fit_ok, s.fit, s.fit_message);
  out["fit_p_fixed"] = PowerLawFitJson(s.fit_fixed_ok, s.fit_fixed, s.fit_fixed_message);
  out["fit_z"] = PowerLawFitJson(s.z_fit_ok, s.z_fit, s.z_fit_message);
  out["beta"] = p.Beta();
  out["beta_error"] = p.BetaError();
  out["theta"] = p.Theta();
  out["theta_error"] = p.ThetaError();
  out["phi_c"] = p.PhiC();
  nlohmann::json rows = nlohmann::json::array();
  for (const SweepRow& r : s.rows) rows.push_back(SweepRowJson(r));
  out["rows"] = rows;
  std::int64_t iterations = 0;
  for (const SweepRow& r : s.rows) iterations += r.iterations;
  out["iterations"] = iterations;  // minimiser iterations over the ladder (not the bisection)
  if (!s.rows.empty()) {
    const SweepRow& last = s.rows.back();
    out["final"] = {{"phi", last.phi},
                    {"pressure", last.pressure},
                    {"sigma", {last.sigma_xx, last.sigma_yy, last.sigma_zz}},
                    {"z_mean", last.z_mean},
                    {"z_nonrattler", last.z_nonrattler},
                    {"rattler_fraction", last.rattler_fraction},
                    {"residual_force", last.residual}};
  }
  if (!p.moduli.empty()) {
    std::vector<double> phis, ps;
    for (std::size_t k = 0; k < p.moduli.size() && k < s.rows.size(); ++k) {
      phis.push_back(s.rows[k].phi);
      ps.push_back(s.rows[k].pressure);
    }
    nlohmann::json mj = RigidityOnsetJson(p.rigidity, phis, ps);
    if (p.rigidity.found && p.jamming_point_located)
      mj["onset_phi_minus_phi_c"] = mj["onset_phi"].get<double>() - p.jamming_point.phi_c;
    out["rigidity"] = mj;
  }
  return out;
}

}  // namespace jampack
