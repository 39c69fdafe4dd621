#include "soft_options.h"

#include <cstdio>

#include "jampack/core/error.h"

namespace jampack::app {

void SoftArgs::AddTo(CLI::App* c) {
  c->add_option("--law", law, "Contact law: hertz (default) or harmonic");
  c->add_option("--shear-modulus", shear_modulus, "Grain shear modulus G [Pa] (default 29e9, glass)");
  c->add_option("--poisson", poisson, "Grain Poisson ratio (default 0.2)");
  c->add_option("--epsilon", epsilon, "Harmonic law energy scale [J] (default 1e-9)");
  c->add_option("--minimizer", minimizer, "fire or lbfgs (default lbfgs)");
  c->add_option("--force-tol", force_tolerance, "Converged when max |F| / <F_n> is below this (default 1e-12)");
  c->add_option("--max-step", max_step, "Largest affine compression step in phi")->capture_default_str();
  c->add_option("--max-strain-step", max_strain_step, "Largest step of the z strain 1 - Lz/Lz0 for --sigma-zz (default 1e-3)");
  c->add_option("--pressure-tol", pressure_tolerance, "Relative tolerance on a target pressure or sigma_zz (default 1e-6)");
}

ContactLaw LawFromOptions(const std::string& law, double shear_modulus, double poisson, double epsilon) {
  ContactLaw l;
  if (law == "hertz") l.kind = ContactLaw::kHertz;
  else if (law == "harmonic") l.kind = ContactLaw::kHarmonic;
  else throw Error("--law '" + law + "': use hertz or harmonic");
  l.material.shear_modulus = shear_modulus;
  l.material.poisson = poisson;
  l.epsilon = epsilon;
  std::string why;
  if (!l.IsValid(&why)) throw Error(why);
  return l;
}

namespace {
// The contact law recorded by `compress`/`sweep` (meta.options) or `generate` (meta.options.soft).
const nlohmann::json* RecordedLaw(const nlohmann::json& meta) {
  if (!meta.is_object() || !meta.contains("options") || !meta["options"].is_object()) return nullptr;
  const nlohmann::json& o = meta["options"];
  if (o.contains("law")) return &o;
  if (o.contains("soft") && o["soft"].is_object() && o["soft"].contains("law")) return &o["soft"];
  return nullptr;
}

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}
}  // namespace

void StateLawArgs::AddTo(CLI::App* c) {
  law_opt_ = c->add_option("--law", law, "Contact law: hertz or harmonic (default: the file's, else hertz)");
  g_opt_ = c->add_option("--shear-modulus", shear_modulus, "Grain shear modulus G [Pa] (default: the file's, else 29e9)");
  nu_opt_ = c->add_option("--poisson", poisson, "Grain Poisson ratio (default: the file's, else 0.2)");
  eps_opt_ = c->add_option("--epsilon", epsilon, "Harmonic energy scale [J] (default: the file's, else 1e-9)");
}

ContactLaw StateLawArgs::Resolve(const nlohmann::json& meta, std::string* description) const {
  std::string l = law;
  double g = shear_modulus, nu = poisson, eps = epsilon;
  const nlohmann::json* rec = RecordedLaw(meta);
  bool used = false;
  if (rec) {
    auto take = [&](const char* key, const CLI::Option* opt, auto& dst) {
      if (!(opt && opt->count() > 0) && rec->contains(key)) {
        try {
          dst = (*rec)[key].get<std::decay_t<decltype(dst)>>();
        } catch (const nlohmann::json::exception&) {
          throw Error(std::string("the file's provenance has a malformed '") + key + "' (give it on the command line)");
        }
        used = true;
      }
    };
    take("law", law_opt_, l);
    take("shear_modulus_pa", g_opt_, g);
    take("poisson", nu_opt_, nu);
    take("epsilon_j", eps_opt_, eps);
  }
  const ContactLaw result = LawFromOptions(l, g, nu, eps);
  if (description) {
    const std::string source = used ? "from the file's provenance" : (rec ? "from the command line" : "defaults / command line");
    *description = result.kind == ContactLaw::kHertz
                       ? "hertz (G = " + Num(result.material.shear_modulus) + " Pa, nu = " + Num(result.material.poisson) +
                             "), " + source
                       : "harmonic (epsilon = " + Num(result.epsilon) + " J, alpha = 2), " + source;
  }
  return result;
}

ContactLaw SoftArgs::Law() const { return LawFromOptions(law, shear_modulus, poisson, epsilon); }

nlohmann::json JammingPointJson(const JammingPointSummary& s) {
  return {{"termination", TerminationName(s.termination)},
          {"message", s.message},
          {"phi_c", s.phi_c},
          {"phi_lo", s.phi_lo},
          {"phi_hi", s.phi_hi},
          {"pressure", s.pressure},
          {"z_nonrattler", s.z_nonrattler},
          {"rattler_fraction", s.rattler_fraction},
          {"isostatic_excess", s.isostatic_excess},
          {"minimizations", s.minimizations},
          {"hypostatic_stalls", s.hypostatic_stalls},
          {"restarts", s.restarts}};
}

MinimizerOptions SoftArgs::Minimizer() const {
  MinimizerOptions m = ProtocolMinimizerDefaults();
  if (minimizer == "fire") m.method = MinimizerOptions::Method::kFire;
  else if (minimizer == "lbfgs") m.method = MinimizerOptions::Method::kLbfgs;
  else throw Error("--minimizer '" + minimizer + "': use fire or lbfgs");
  m.force_tolerance = force_tolerance;
  std::string why;
  if (!m.IsValid(&why)) throw Error("minimizer: " + why);
  return m;
}

nlohmann::json SoftArgs::ToJson() const {
  return {{"law", law},           {"shear_modulus_pa", shear_modulus}, {"poisson", poisson},
          {"epsilon_j", epsilon}, {"minimizer", minimizer},           {"force_tolerance", force_tolerance},
          {"max_step", max_step}, {"max_strain_step", max_strain_step},
          {"pressure_tolerance", pressure_tolerance}};
}

CompressionSummary RunSoftTarget(const SoftArgs& soft, double phi, double pressure, double sigma_zz,
                                 State& state, Reporter* reporter, nlohmann::json& opts) {
  if (sigma_zz > 0.0) {
    CompressUniaxialOptions o;
    o.target_sigma_zz = sigma_zz;
    o.relative_tolerance = soft.pressure_tolerance;
    o.max_strain_step = soft.max_strain_step;
    o.law = soft.Law();
    o.minimizer = soft.Minimizer();
    opts["target_sigma_zz_pa"] = sigma_zz;
    return CompressUniaxial(o, state, reporter);
  }
  if (pressure > 0.0) {
    CompressToPressureOptions o;
    o.target_pressure = pressure;
    o.relative_tolerance = soft.pressure_tolerance;
    o.max_step = soft.max_step;
    o.law = soft.Law();
    o.minimizer = soft.Minimizer();
    opts["target_pressure_pa"] = pressure;
    return CompressToPressure(o, state, reporter);
  }
  CompressToPhiOptions o;
  o.target_phi = phi;
  o.max_step = soft.max_step;
  o.law = soft.Law();
  o.minimizer = soft.Minimizer();
  opts["target_phi"] = phi;
  return CompressToPhi(o, state, reporter);
}

nlohmann::json CompressionJson(const CompressionSummary& s) {
  nlohmann::json j;
  j["phi"] = s.phi;
  j["pressure"] = s.pressure;
  nlohmann::json sig = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) sig.push_back({s.stress(r, 0), s.stress(r, 1), s.stress(r, 2)});
  j["sigma"] = sig;
  j["energy"] = s.energy;
  j["contacts"] = s.contacts;
  j["z_mean"] = s.z_mean;
  j["z_nonrattler"] = s.z_nonrattler;
  j["rattler_fraction"] = s.rattler_fraction;
  j["isostatic_excess"] = s.isostatic_excess;
  j["residual_force"] = s.residual;
  j["unjammed"] = s.unjammed;
  j["max_overlap"] = s.max_overlap;
  j["iterations"] = s.iterations;
  j["minimizations"] = s.minimizations;
  j["wall_seconds"] = s.wall_seconds;
  j["termination"] = TerminationName(s.termination);
  j["message"] = s.message;
  if (s.uniaxial) j["strain_zz"] = s.strain_zz;  // 1 - Lz/Lz0, compressive positive
  j["phi_c"] = nullptr;  // not located by these protocols
  return j;
}

}  // namespace jampack::app
