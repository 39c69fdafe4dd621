#include "jampack/pipeline/frictional_ladder.h"

#include "jampack/core/error.h"
#include "jampack/stiffness/frictional_stiffness.h"

#include <cmath>
#include <limits>

namespace jampack {

const std::vector<std::string> kFrictionalRungColumns = {
    "step [1]",          "target_pressure [Pa]", "pressure [Pa]",        "sigma_xx [Pa]",    "sigma_yy [Pa]",
    "sigma_zz [Pa]",     "phi [1]",              "z_mean [1]",           "z_nonrattler [1]", "rattlers [1]",
    "contacts [1]",      "sliding [1]",          "max_mobilisation [1]", "residual_force [1]",
    "residual_torque [1]", "dissipated [J]",     "increments [1]",       "solver_steps [1]"};
const std::vector<std::string> kFrictionalModuliColumns = {
    "step [1]", "phi [1]", "pressure [Pa]", "K [Pa]", "K_affine [Pa]", "G [Pa]", "G_affine [Pa]", "G_over_K [1]",
    "rigid [1]", "stable [1]", "z_nonrattler [1]", "z_iso_generalised [1]", "sliding [1]", "min_eigenvalue [Pa]",
    "lambda_1 [N/m]", "lambda_1_over_mean_diagonal [1]", "negative_modes [1]", "zero_modes [1]", "free_spins [1]"};

bool FrictionalLadderOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why) *why = "frictional ladder: " + w;
    return false;
  };
  std::string w;
  if (!stage.IsValid(&w)) return fail(w);
  if (target_pressures.empty()) return fail("no target pressure");
  for (std::size_t k = 0; k < target_pressures.size(); ++k)
    if (!(target_pressures[k] > 0.0) || !std::isfinite(target_pressures[k]) ||
        (k > 0 && !(target_pressures[k] > target_pressures[k - 1])))
      return fail("the target pressures must be finite, > 0 and increasing");
  if (!(pressure_tolerance > 0.0 && pressure_tolerance < 1.0)) return fail("pressure_tolerance must be in (0, 1)");
  if (!(max_step > 0.0 && max_step <= 0.1)) return fail("max_step must be in (0, 0.1]");
  if (moduli && modes < 1) return fail("modes must be >= 1");
  return true;
}

nlohmann::json FrictionalRungJson(const FrictionalRung& r) {
  nlohmann::json row = FrictionalSummaryJson(r.stage);
  row["step"] = r.step;
  row["target_pressure_pa"] = r.target_pressure;
  if (!r.Reached()) return row;
  if (r.has_moduli) {
    const ModuliSummary& m = r.moduli;
    row["moduli"] = {{"K", m.bulk}, {"G", m.shear}, {"G_over_K", m.g_over_k}, {"rigid", m.rigid},
                     {"stable", m.positive_definite}, {"z_iso_generalised", m.z_iso_generalised},
                     {"lowest_eigenvalues_n_per_m", r.modes.eigenvalues}, {"negative_modes", r.modes.negative_modes},
                     {"zero_modes", r.modes.zero_modes}};
  }
  AddVerdict(row, r.verdict);
  return row;
}

std::vector<double> FrictionalRungRow(const FrictionalRung& r) {
  const FrictionalReport& p = r.stage.report;
  return {double(r.step),      r.target_pressure,   p.pressure,          p.stress(0, 0),         p.stress(1, 1),
          p.stress(2, 2),      p.phi,               p.z,                 p.z_nonrattler,         double(p.rattlers),
          double(p.contacts),  double(p.sliding),   p.max_mobilisation,  p.residual_force,       p.residual_torque,
          r.stage.dissipated,  double(r.stage.increments), double(r.stage.iterations)};
}

std::vector<double> FrictionalModuliRow(const FrictionalRung& r) {
  const ModuliSummary& m = r.moduli;
  const LowestModesSummary& lm = r.modes;
  const double l1 = lm.eigenvalues.empty() ? std::numeric_limits<double>::quiet_NaN() : lm.eigenvalues.front();
  return {double(r.step), r.stage.report.phi, r.stage.report.pressure, m.bulk, m.bulk_affine, m.shear, m.shear_affine,
          m.g_over_k, double(m.rigid), double(m.positive_definite), m.z_nonrattler, m.z_iso_generalised,
          double(m.sliding), m.min_eigenvalue, l1, lm.mean_diagonal > 0.0 ? l1 / lm.mean_diagonal : l1,
          double(lm.negative_modes), double(lm.zero_modes), double(lm.free_spins)};
}

std::vector<FrictionalRung> RunFrictionalLadder(const FrictionalLadderOptions& options, State& state,
                                                std::size_t first,
                                                const std::function<void(const FrictionalRung&, const State&)>& on_rung,
                                                Reporter* reporter) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  const double mu = options.stage.material.friction;
  ContactLaw law;  // the normal law of the verdicts and moduli (mu passed on its own)
  law.kind = ContactLaw::kHertz;
  law.material = options.stage.material;
  law.material.friction = 0.0;
  ModuliOptions mod;
  mod.law = law;
  mod.min_contacts = 2;
  std::vector<FrictionalRung> out;
  for (std::size_t k = first; k < options.target_pressures.size(); ++k) {
    FrictionalRung r;
    r.step = k;
    r.target_pressure = options.target_pressures[k];
    FrictionalOptions stage = options.stage;
    stage.resume = options.stage.resume && k == first;  // (a snapshot continues the first rung only)
    r.stage = FrictionalCompressToPressure(stage, r.target_pressure, options.pressure_tolerance, options.max_step,
                                           state, reporter);
    if (r.Reached()) {
      if (options.moduli) {
        const std::vector<FrictionalContact> contacts = FrictionalContacts(options.stage, state);  // once for both
        std::unique_ptr<PinnedFactor> factor;  // the moduli's, reused by the modes
        r.moduli = ComputeFrictionalModuliFromContacts(mod, mu, contacts, state.packing.size(),
                                                       state.packing.box.Volume(), state.packing.PackingFraction(),
                                                       &factor);
        LowestModesOptions lo;
        lo.k = options.modes;
        lo.min_contacts = mod.min_contacts;
        r.modes = LowestFrictionalModes(lo, mu, contacts, state.packing.size(), factor.get());
        r.has_moduli = true;
      }
      r.verdict = AssessFrictionalState(state, law, mu, {}, r.has_moduli ? &r.moduli : nullptr);
    }
    out.push_back(r);
    if (on_rung) on_rung(out.back(), state);
    if (!out.back().Reached()) break;
  }
  return out;
}

}  // namespace jampack
