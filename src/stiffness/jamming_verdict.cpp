// One jamming verdict for a state (see jamming_verdict.h).
#include "jampack/stiffness/jamming_verdict.h"

#include "jampack/analysis/contact_forces.h"
#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/stiffness/modes.h"
#include "jampack/stiffness/moduli.h"

#include <algorithm>
#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <cstdio>
#include <sstream>
#include <utility>
#include <vector>

namespace jampack {

bool JammingVerdictOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (!std::isfinite(force_balance_tolerance) || !(force_balance_tolerance > 0.0))
    s << "jamming verdict: force balance tolerance must be finite and > 0 (got " << force_balance_tolerance << ")";
  else if (!std::isfinite(roundoff_factor) || !(roundoff_factor >= 1.0))
    s << "jamming verdict: round-off factor must be finite and >= 1 (got " << roundoff_factor << ")";
  else if (!std::isfinite(gap_tolerance) || !(gap_tolerance >= 0.0) || gap_tolerance > 1e-2)
    s << "jamming verdict: gap tolerance must be in [0, 1e-2] (got " << gap_tolerance << ")";
  else if (cell_strains != 0 && cell_strains != kCellShapeStrains)
    s << "jamming verdict: cell strains must be 0 (fixed cell) or " << kCellShapeStrains << " (shape relaxed) (got "
      << cell_strains << ")";
  else
    return true;
  if (why) *why = s.str();
  return false;
}

namespace {

// The strain that dominates the softest eigenvector of the relaxed C (Mandel form, Voigt order
// xx, yy, zz, yz, xz, xy): a simple shear "yz" / "xz" / "xy", or for a mostly normal vector the
// pure shear of its largest positive and negative components, e.g. "xx-yy".
std::string SoftestStrain(const Matrix6& c_relaxed) {
  Eigen::SelfAdjointEigenSolver<Matrix6> es(MandelSymmetric(c_relaxed));
  const Vector6 u = es.eigenvectors().col(0);
  static const char* kName[6] = {"xx", "yy", "zz", "yz", "xz", "xy"};
  int big = 0;
  for (int k = 1; k < 6; ++k)
    if (std::abs(u[k]) > std::abs(u[big])) big = k;
  if (big >= 3) return kName[big];
  int hi = 0, lo = 0;
  for (int k = 1; k < 3; ++k) {
    if (u[k] > u[hi]) hi = k;
    if (u[k] < u[lo]) lo = k;
  }
  if (hi == lo) return kName[big];
  return std::string(kName[std::min(hi, lo)]) + "-" + kName[std::max(hi, lo)];
}

}  // namespace

ModuliOptions VerdictModuliOptions(const ContactLaw& law) {
  ModuliOptions mo;
  mo.law = law;
  mo.require_equilibrium = false;  // the verdict checks balance itself, against the round-off floor too
  return mo;
}

JammingVerdict AssessJamming(const Packing& packing, const ContactLaw& law, const JammingVerdictOptions& options,
                             const ModuliSummary* moduli) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (!packing.IsValid(&why)) throw Error("jamming verdict: " + why);
  if (!law.IsValid(&why)) throw Error("jamming verdict: " + why);
  const std::size_t n = packing.size();

  JammingVerdict v;
  const GapReport gap = MinimumGap(packing);
  v.soft = std::isfinite(gap.min_relative_gap) && gap.min_relative_gap < -options.gap_tolerance;
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  std::vector<PairContact> force_contacts;
  if (v.soft) {
    force_contacts = ForceContacts(packing, law);
    pairs.reserve(force_contacts.size());
    for (const PairContact& c : force_contacts) pairs.emplace_back(c.i, c.j);
  } else {
    ContactNetworkOptions co;
    co.gap_tolerance = options.gap_tolerance;
    pairs = FindContacts(packing, co).pairs;
  }
  v.contacts = pairs.size();
  const std::vector<char> rattler = RecursiveRattlers(n, pairs, 4);
  for (char r : rattler) v.n_rattlers += r ? 1 : 0;
  v.n_nonrattlers = n - v.n_rattlers;
  for (const auto& pr : pairs)
    if (!rattler[pr.first] && !rattler[pr.second]) ++v.contacts_nonrattler;
  v.rattler_fraction = n > 0 ? static_cast<double>(v.n_rattlers) / static_cast<double>(n) : 0.0;
  if (v.n_nonrattlers > 0) {
    v.z_nonrattler = 2.0 * static_cast<double>(v.contacts_nonrattler) / static_cast<double>(v.n_nonrattlers);
    v.isostatic_excess = IsostaticExcess(v.contacts_nonrattler, v.n_nonrattlers, options.cell_strains);
  }
  if (v.soft) {
    v.residual = ResidualForce(force_contacts, n);
    double k_max = 0.0, sum_f = 0.0;
    for (const PairContact& c : force_contacts) {
      k_max = std::max(k_max, c.stiffness);
      sum_f += c.normal_force;
    }
    const Vec3 L = packing.box.Lengths();
    const double mean_f = force_contacts.empty() ? 0.0 : sum_f / static_cast<double>(force_contacts.size());
    v.roundoff_floor = mean_f > 0.0 ? std::numeric_limits<double>::epsilon() * L.maxCoeff() * k_max / mean_f : 0.0;
  }

  const bool balanced = !v.soft || v.residual <= std::max(options.force_balance_tolerance,
                                                          options.roundoff_factor * v.roundoff_floor);
  v.jammed = v.n_nonrattlers > 0 && balanced && v.isostatic_excess >= 0;

  std::string hard;  // "hard spheres at reduced pressure P" for hard-sphere states
  if (!v.soft) {
    char b[96];
    if (std::isfinite(options.hard_sphere_reduced_pressure))
      std::snprintf(b, sizeof b, "hard spheres at reduced pressure %.3g", options.hard_sphere_reduced_pressure);
    else
      std::snprintf(b, sizeof b, "hard spheres");
    hard = b;
  }
  char figures[160];
  std::snprintf(figures, sizeof figures, "Z' = %.4f, rattlers %.2f %%", v.z_nonrattler, 100.0 * v.rattler_fraction);
  char buf[512];
  if (v.n_nonrattlers == 0) {
    std::snprintf(buf, sizeof buf, "NOT JAMMED: %s%sno rigid backbone (%zu contacts, every grain a rattler)",
                  hard.c_str(), hard.empty() ? "" : ", ", v.contacts);
  } else if (!balanced) {
    std::snprintf(buf, sizeof buf,
                  "NOT JAMMED: not in force balance (largest net force %.2e of the mean contact force), excess %ld, %s",
                  v.residual, v.isostatic_excess, figures);
  } else if (v.isostatic_excess < 0) {
    std::snprintf(buf, sizeof buf,
                  "NOT JAMMED: %s%scontact network hypostatic (excess %ld: at least %ld floppy modes %s), %s",
                  hard.c_str(), hard.empty() ? "" : ", ", v.isostatic_excess,
                  std::max(0L, -v.isostatic_excess - 1), options.cell_strains ? "with the cell shape free" : "at fixed cell",
                  figures);
  } else {
    const char* kind = options.cell_strains ? (v.isostatic_excess <= 2 ? "isostatic with the cell shape free"
                                                                       : "hyperstatic with the cell shape free")
                                            : (v.isostatic_excess <= 2 ? "isostatic" : "hyperstatic");
    std::string unstable;  // why a balanced, non-hypostatic soft state is not a stable minimum
    if (v.soft && options.test_stability) {
      const ModuliOptions mo = VerdictModuliOptions(law);
      try {
        // The force-bearing contacts found above feed both the moduli and the mode count.
        const ModuliSummary m = moduli ? *moduli
                                       : ComputeModuliFromContacts(mo, force_contacts, n, packing.box.Volume(),
                                                                   packing.PackingFraction());
        v.stability_tested = true;
        v.hessian_positive_definite = m.positive_definite;
        v.shear_stable = m.rigid;
        v.c_min_eigenvalue = m.min_eigenvalue;
        v.c_max_eigenvalue = m.max_eigenvalue;
        if (!m.positive_definite) {
          // How many: the lowest eigenvalues (modes.h) count the zero modes.
          LowestModesOptions lo;
          const LowestModesSummary z = LowestModesFromContacts(lo, force_contacts, n, "contact law");
          v.zero_modes = static_cast<long>(z.zero_modes);
          char b[160];
          if (z.termination == Termination::kConverged && z.zero_modes > 0)
            std::snprintf(b, sizeof b, "floppy (%s%zu zero modes of the Hessian beyond the translations)",
                          z.zero_modes_lower_bound ? "at least " : "", z.zero_modes);
          else
            std::snprintf(b, sizeof b, "floppy (the Hessian has a zero mode beyond the translations)");
          unstable = b;
        } else {
          v.zero_modes = 0;
        }
        if (!m.rigid) v.unstable_strain = SoftestStrain(m.c_relaxed);
      } catch (const Error& e) {
        if (std::string(e.what()).find("not positive semi-definite") == std::string::npos) throw;
        v.stability_tested = true;
        unstable = "not a stable energy minimum (the Hessian has a negative eigenvalue)";
      }
    }
    if (!unstable.empty()) {
      v.jammed = false;
      std::snprintf(buf, sizeof buf, "NOT JAMMED: %s, excess %ld, %s, force balance %.1e", unstable.c_str(),
                    v.isostatic_excess, figures, v.residual);
    } else if (v.stability_tested && v.shear_stable) {
      std::snprintf(buf, sizeof buf, "JAMMED, shear-stable: %s (excess %ld), %s, force balance %.1e", kind,
                    v.isostatic_excess, figures, v.residual);
    } else if (v.stability_tested) {
      std::snprintf(buf, sizeof buf,
                    "JAMMED, unstable to shear (%s): %s (excess %ld), %s, force balance %.1e; relaxed C eigenvalue %.3g Pa",
                    v.unstable_strain.c_str(), kind, v.isostatic_excess, figures, v.residual, v.c_min_eigenvalue);
    } else if (v.soft)
      std::snprintf(buf, sizeof buf, "JAMMED: %s (excess %ld), %s, force balance %.1e; shear stability not tested",
                    kind, v.isostatic_excess, figures, v.residual);
    else
      std::snprintf(buf, sizeof buf, "JAMMED (%s): %s contact network (excess %ld), %s; shear stability not tested",
                    hard.c_str(), kind, v.isostatic_excess, figures);
  }
  v.line = buf;
  return v;
}

JammingVerdict AssessFrictionalState(const State& state, const ContactLaw& law, double mu,
                                     const JammingVerdictOptions& options, const ModuliSummary* moduli) {
  std::string why;
  if (!options.IsValid(&why)) throw Error("frictional verdict: " + why);
  const Packing& p = state.packing;
  const std::size_t n = p.size();
  const std::vector<PairContact> contacts = StateContactForces(state, law);
  JammingVerdict v;
  v.soft = std::any_of(contacts.begin(), contacts.end(), [](const PairContact& c) { return c.normal_force > 0.0; });
  v.contacts = contacts.size();
  const std::vector<char> rattler = ContactRattlers(n, contacts, RattlerMinContacts(true));
  for (char r : rattler) v.n_rattlers += r;
  v.n_nonrattlers = n - v.n_rattlers;
  for (const PairContact& c : contacts) v.contacts_nonrattler += !rattler[c.i] && !rattler[c.j];
  v.rattler_fraction = n ? double(v.n_rattlers) / double(n) : 0.0;
  v.z_nonrattler = v.n_nonrattlers ? 2.0 * double(v.contacts_nonrattler) / double(v.n_nonrattlers) : 0.0;
  v.isostatic_excess = v.n_nonrattlers ? long(v.contacts_nonrattler) - (2L * long(v.n_nonrattlers) - 1L) : 0;
  const double force = ResidualForce(contacts, n), torque = ResidualTorque(p, contacts);
  v.residual = std::max(force, torque);
  const double pressure = ContactStress(p, contacts).trace() / 3.0;
  const bool balanced = v.soft && v.residual <= options.force_balance_tolerance;
  v.jammed = balanced && pressure > 0.0 && v.n_nonrattlers > 0;
  char mu_text[48] = "";
  if (std::isfinite(mu)) std::snprintf(mu_text, sizeof mu_text, ", mu = %g", mu);
  char buf[768];
  if (!v.soft)
    std::snprintf(buf, sizeof buf, "NOT JAMMED (frictional%s): no overlapping contacts", mu_text);
  else if (!v.jammed)
    std::snprintf(buf, sizeof buf,
                  "NOT JAMMED (frictional%s): not in force and torque balance (residual force %.2e, torque %.2e of "
                  "<F_n>; tolerance %.0e), Z' = %.4f, rattlers (fewer than 2 contacts) %.2f %%",
                  mu_text, force, torque, options.force_balance_tolerance, v.z_nonrattler, 100.0 * v.rattler_fraction);
  else {
    std::string stability = "stability not tested here (jampack moduli: the frictional stiffness matrix)";
    if (moduli) {
      v.stability_tested = true;
      v.hessian_positive_definite = moduli->positive_definite;
      v.shear_stable = moduli->rigid;
      v.c_min_eigenvalue = moduli->min_eigenvalue;
      v.c_max_eigenvalue = moduli->max_eigenvalue;
      stability = std::string(moduli->rigid ? "rigid" : "NOT rigid (relaxed C not positive definite)") +
                  (moduli->positive_definite
                       ? ", stable (symmetric part of the frictional stiffness matrix positive definite)"
                       : ", NOT certified stable (symmetric part of the frictional stiffness matrix not positive "
                         "definite)");
    }
    std::snprintf(buf, sizeof buf,
                  "JAMMED (frictional equilibrium%s): force and torque balance (residual %.2e, torque %.2e of <F_n>), "
                  "p = %.6g Pa with the tangential forces, Z' = %.4f (Z_iso = 4: excess %ld), rattlers (fewer than 2 "
                  "contacts) %.2f %%; %s",
                  mu_text, force, torque, pressure, v.z_nonrattler, v.isostatic_excess, 100.0 * v.rattler_fraction,
                  stability.c_str());
  }
  v.line = buf;
  return v;
}

JammingVerdict StateVerdict(const Packing& packing, const ContactLaw& law, double hard_sphere_reduced_pressure,
                            int cell_strains, const ModuliSummary* moduli) {
  JammingVerdictOptions o;
  o.hard_sphere_reduced_pressure = hard_sphere_reduced_pressure;
  o.cell_strains = cell_strains;
  // The stiffness-matrix test (zero modes, shear stability) costs ~2 s at N = 10^4 and minutes
  // and GB at 10^5: every command runs it up to kStabilityTestMaxN grains; `moduli` beyond.
  o.test_stability = packing.size() <= kStabilityTestMaxN;
  return AssessJamming(packing, law, o, moduli);
}

nlohmann::json VerdictJson(const JammingVerdict& v) {
  return {{"line", v.line},
          {"jammed", v.jammed},
          {"soft", v.soft},
          {"contacts", v.contacts},
          {"isostatic_excess", v.isostatic_excess},
          {"z_nonrattler", v.z_nonrattler},
          {"rattler_fraction", v.rattler_fraction},
          {"residual_force", std::isfinite(v.residual) ? nlohmann::json(v.residual) : nlohmann::json()},
          {"roundoff_floor", std::isfinite(v.roundoff_floor) ? nlohmann::json(v.roundoff_floor) : nlohmann::json()},
          {"stability_tested", v.stability_tested},
          {"hessian_positive_definite", v.stability_tested ? nlohmann::json(v.hessian_positive_definite) : nlohmann::json()},
          {"shear_stable", v.stability_tested ? nlohmann::json(v.shear_stable) : nlohmann::json()},
          {"c_min_eigenvalue_pa", v.stability_tested ? nlohmann::json(v.c_min_eigenvalue) : nlohmann::json()},
          {"unstable_strain", v.unstable_strain}};
}

void AddVerdict(nlohmann::json& summary, const JammingVerdict& v) {
  summary["verdict"] = v.line;
  summary["jammed"] = v.jammed;
  summary["final_state"] = VerdictJson(v);
}

}  // namespace jampack
