// jampack info: summary of a packing file (size, box, packing fraction, radii, gaps, contacts).
#include "commands.h"
#include "common.h"
#include "jampack/analysis/contact_forces.h"
#include "jampack/analysis/contacts.h"
#include "jampack/stiffness/jamming_verdict.h"
#include "jampack/core/error.h"
#include "jampack/io/formats.h"
#include "soft_options.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <vector>

namespace jampack::app {
namespace {

struct InfoOptions {
  std::string input;
  std::vector<double> box;  // for x y z r tables without a "# box" comment
  bool json = false;
  StateLawArgs law;  // for the verdict of a soft state (default: the file's recorded law)
};

// meta[key], or meta.provenance[key] (where the generator may have put it); null if absent.
nlohmann::json MetaValue(const nlohmann::json& meta, const char* key) {
  if (meta.contains(key)) return meta[key];
  if (meta.contains("provenance") && meta["provenance"].is_object() && meta["provenance"].contains(key))
    return meta["provenance"][key];
  return nullptr;
}

std::string Text(const nlohmann::json& v) {
  if (v.is_null()) return "-";
  return v.is_string() ? v.get<std::string>() : v.dump();
}

// The file's typed law (its law line), or why there is none.
std::string LawLine(const State& state) {
  if (!state.law) return "none recorded (hard spheres, an import, or a file of format 1)";
  const ContactLaw& l = *state.law;
  return l.Describe() + ", mu " + Fmt("%.6g", l.material.friction) + ", density " + Fmt("%.6g", l.material.density) +
         " kg/m^3";
}

void RunInfo(const InfoOptions& o) {
  std::optional<Vec3> box;
  if (!o.box.empty()) box = Vec3(o.box[0], o.box[1], o.box[2]);
  bool table = false;
  try {
    table = FormatFromPath(o.input) == FileFormat::kXyzrTable;
  } catch (const Error&) {
  }
  const State state = table ? ReadXyzrTable(o.input, box) : ReadAnyState(o.input);
  const Packing& p = state.packing;
  const std::size_t n = p.size();

  double mean = p.MeanRadius(), var = 0.0;
  for (double r : p.radius) var += (r - mean) * (r - mean);
  const double polydispersity = std::sqrt(var / n) / mean;  // std/mean of the radius
  const Vec3 L = p.box.Lengths();

  nlohmann::json j;
  j["file"] = o.input;
  j["n"] = n;
  j["box"] = {L[0], L[1], L[2]};
  j["box_orthorhombic"] = p.box.IsOrthorhombic();
  j["box_tilts"] = {p.box.h()(0, 1), p.box.h()(0, 2), p.box.h()(1, 2)};  // xy, xz, yz [m]
  j["volume"] = p.box.Volume();
  j["phi"] = p.PackingFraction();
  j["radius_min"] = p.MinRadius();
  j["radius_mean"] = mean;
  j["radius_max"] = p.MaxRadius();
  j["polydispersity"] = polydispersity;
  j["has_velocities"] = !state.velocity.empty();
  j["has_angular_velocities"] = !state.angular_velocity.empty();
  j["has_rotations"] = !state.rotation.empty();
  j["n_contacts_stored"] = state.contacts.size();
  j["seed"] = MetaValue(state.meta, "seed");
  j["version"] = MetaValue(state.meta, "version");

  // The gap and contact analysis takes any cell.
  const bool analysable = true;
  GapReport gap;
  ContactNetwork net;
  j["min_relative_gap"] = nullptr;  // JSON has no infinity: +inf (no pair within reach) is null too
  j["contacts"] = nullptr;
  if (analysable) {
    gap = MinimumGap(p);
    net = FindContacts(p);
    if (std::isfinite(gap.min_relative_gap)) {
      j["min_relative_gap"] = gap.min_relative_gap;
      j["min_gap_pair"] = {gap.i, gap.j};
    }
    j["contacts"] = {{"n", net.pairs.size()},
                     {"z_mean", net.z_mean},
                     {"z_nonrattler", net.z_nonrattler},
                     {"n_rattlers", net.n_rattlers},
                     {"isostatic_excess", net.isostatic_excess}};
  }
  // The one verdict (stiffness/jamming_verdict.h), under the file's contact law.
  std::string law_text;
  const ContactLaw law = o.law.ForState(state, &law_text);
  double reduced_pressure = std::nan("");
  if (state.meta.contains("hard_sphere") && state.meta["hard_sphere"].is_object() &&
      state.meta["hard_sphere"].contains("reduced_pressure") && state.meta["hard_sphere"]["reduced_pressure"].is_number())
    reduced_pressure = state.meta["hard_sphere"]["reduced_pressure"].get<double>();
  // A frictional state (stored tangential forces): force and torque balance with them, the
  // frictional rattler rule (fewer than 2 contacts) and its Z' (AssessFrictionalState).
  const bool frictional = HasTangentialForces(state);
  double mu = std::nan("");
  if (state.law && state.law->material.friction > 0.0)
    mu = state.law->material.friction;  // the file's law line
  else if (state.meta.contains("options") && state.meta["options"].is_object() &&
           state.meta["options"].contains("friction") && state.meta["options"]["friction"].is_number())
    mu = state.meta["options"]["friction"].get<double>();  // a version-1 file's provenance
  const JammingVerdict verdict = frictional ? AssessFrictionalState(state, law, mu)
                                            : StateVerdict(p, law, reduced_pressure, CellStrainsOf(state.meta));
  AddVerdict(j, verdict);
  j["frictional"] = frictional;
  if (frictional) {
    const std::vector<PairContact> fc = StateContactForces(state, law);
    const Mat3 sigma = ContactStress(p, fc);
    j["friction"] = std::isfinite(mu) ? nlohmann::json(mu) : nlohmann::json();
    j["pressure_pa"] = sigma.trace() / 3.0;
    j["sigma_zz_pa"] = sigma(2, 2);
    j["contacts"]["n_rattlers"] = verdict.n_rattlers;
    j["contacts"]["z_nonrattler"] = verdict.z_nonrattler;
    j["contacts"]["isostatic_excess"] = verdict.isostatic_excess;
    j["contacts"]["rattler_rule"] = "fewer than 2 contacts, recursively (frictional)";
  }
  j["verdict_law"] = law_text;
  j["law"] = state.law ? ToJson(*state.law) : nlohmann::json();  // the file's law line (State::law)
  j["meta"] = state.meta;

  if (o.json) {
    std::cout << j.dump(2) << '\n';
    return;
  }
  std::cout << "file            " << o.input << '\n'
            << "n               " << n << '\n'
            << "box             " << Fmt("%.9g", L[0]) << " x " << Fmt("%.9g", L[1]) << " x " << Fmt("%.9g", L[2])
            << " m"
            << (p.box.IsOrthorhombic() ? std::string()
                                       : Fmt(" (triclinic: tilts xy %.9g", p.box.h()(0, 1)) +
                                             Fmt(" xz %.9g", p.box.h()(0, 2)) + Fmt(" yz %.9g m)", p.box.h()(1, 2)))
            << '\n'
            << "volume          " << Fmt("%.9g", p.box.Volume()) << " m^3\n"
            << "phi             " << Fmt("%.9f", p.PackingFraction()) << '\n'
            << "radius          min " << Fmt("%.9g", p.MinRadius()) << "  mean " << Fmt("%.9g", mean) << "  max "
            << Fmt("%.9g", p.MaxRadius()) << " m\n"
            << "polydispersity  " << Fmt("%.6f", polydispersity) << " (std/mean)\n"
            << "velocities      " << (state.velocity.empty() ? "no" : "yes") << '\n'
            << "stored contacts " << state.contacts.size() << '\n'
            << "law             " << LawLine(state) << '\n'
            << "seed            " << Text(j["seed"]) << '\n'
            << "version         " << Text(j["version"]) << '\n'
            << "min gap         ";
  if (!analysable) {
    std::cout << "n/a (needs an orthorhombic box)\ncontacts        n/a\nverdict         " << verdict.line << '\n';
    return;
  }
  if (std::isfinite(gap.min_relative_gap))
    std::cout << Fmt("%.6e", gap.min_relative_gap) << " of R_i+R_j (pair " << gap.i << ", " << gap.j << ")\n";
  else
    std::cout << "no pair within reach\n";
  if (frictional)
    std::cout << "contacts        " << net.pairs.size() << " (z = " << Fmt("%.4f", net.z_mean) << ", "
              << verdict.n_rattlers << " rattlers with fewer than 2 contacts, z' = " << Fmt("%.4f", verdict.z_nonrattler)
              << ", frictional isostatic excess " << verdict.isostatic_excess << ")\n"
              << "stress          p = " << Fmt("%.6g", j["pressure_pa"].get<double>()) << " Pa, sigma_zz = "
              << Fmt("%.6g", j["sigma_zz_pa"].get<double>()) << " Pa (normal + tangential forces)\n";
  else
    std::cout << "contacts        " << net.pairs.size() << " (z = " << Fmt("%.4f", net.z_mean) << ", "
            << net.n_rattlers << " rattlers, z' = " << Fmt("%.4f", net.z_nonrattler)
            << ", isostatic excess " << net.isostatic_excess << (CellStrainsOf(state.meta) ? " at fixed cell" : "") << ")\n";
  std::cout
            << "verdict         " << verdict.line << '\n'
            << "                (" << (verdict.soft ? "soft contacts, forces under " + law_text : "no overlaps: hard-sphere contacts within 1e-9 of R_i+R_j") << ")\n";
}

}  // namespace

void AddInfoCommand(CLI::App& app) {
  auto o = std::make_shared<InfoOptions>();
  CLI::App* cmd = app.add_subcommand("info", "Summarise a packing file");
  cmd->add_option("input", o->input, "Packing file (.jpk, .xyz, .data/.lmp, .txt/.dat/.xyzr)")->required();
  cmd->add_option("--box", o->box, "Box lengths LX LY LZ [m] for x y z r tables")->expected(3);
  cmd->add_flag("--json", o->json, "Print the summary as JSON on stdout");
  o->law.AddTo(cmd, "For the verdict of a soft state: ");
  cmd->callback([o] { RunInfo(*o); });
}

}  // namespace jampack::app
