#include "soft_options.h"

#include "common.h"

#include "jampack/analysis/contact_forces.h"
#include "jampack/core/error.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"
#include "jampack/io/state_file.h"
#include "jampack/stiffness/frictional_stiffness.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>

namespace jampack::app {
namespace {

// The contact law recorded by `compress`/`sweep` (meta.options) or `generate` (meta.options.soft).
const nlohmann::json* RecordedLaw(const nlohmann::json& meta) {
  if (!meta.is_object() || !meta.contains("options") || !meta["options"].is_object()) return nullptr;
  const nlohmann::json& o = meta["options"];
  if (o.contains("law")) return &o;
  if (o.contains("soft") && o["soft"].is_object() && o["soft"].contains("law")) return &o["soft"];
  return nullptr;
}

}  // namespace

void StateLawArgs::AddTo(CLI::App* c, const std::string& prefix) {
  auto help = [&](std::string text) {  // "Contact law ..." alone, "vtk: contact law ..." after a prefix
    if (!prefix.empty()) text[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(text[0])));
    return prefix + text;
  };
  law_opt_ = c->add_option("--law", law, help("Contact law: hertz or harmonic (default: the file's, else hertz)"));
  shear_opt_ = c->add_option("--shear-modulus", shear_modulus,
                             help("Grain shear modulus G [Pa] (default: the file's, else 29e9)"));
  poisson_opt_ = c->add_option("--poisson", poisson, help("Grain Poisson ratio (default: the file's, else 0.2)"));
  epsilon_opt_ = c->add_option("--epsilon", epsilon, help("Harmonic energy scale [J] (default: the file's, else 1e-9)"));
}

ContactLaw LawForState(const State& state, const LawOverrides& given, LawSource* source) {
  const StateLawArgs defaults;
  std::string l = given.law.value_or(defaults.law);
  double g = given.shear_modulus.value_or(defaults.shear_modulus), nu = given.poisson.value_or(defaults.poisson),
         eps = given.epsilon.value_or(defaults.epsilon);
  ContactLaw base;  // density, friction and alpha: the state's law, else the defaults
  LawSource from = LawSource::kDefaults;
  if (state.law) {  // the typed law of the state file's law line
    base = *state.law;
    if (!given.law) l = base.KindName();
    if (!given.shear_modulus) g = base.material.shear_modulus;
    if (!given.poisson) nu = base.material.poisson;
    if (!given.epsilon) eps = base.epsilon;
    from = LawSource::kLawLine;
  } else if (const nlohmann::json* rec = RecordedLaw(state.meta)) {  // files of format version 1
    auto take = [&](const char* key, bool is_given, auto& dst) {
      if (!is_given && rec->contains(key)) {
        dst = (*rec)[key].get<std::decay_t<decltype(dst)>>();
        from = LawSource::kProvenance;
      }
    };
    take("law", given.law.has_value(), l);
    take("shear_modulus_pa", given.shear_modulus.has_value(), g);
    take("poisson", given.poisson.has_value(), nu);
    take("epsilon_j", given.epsilon.has_value(), eps);
  }
  ContactLaw out = LawFromOptions(l, g, nu, eps);
  out.material.density = base.material.density;
  out.material.friction = base.material.friction;
  if (out.kind == base.kind) out.alpha = base.alpha;
  if (source) *source = from;
  return out;
}

ContactLaw StateLawArgs::ForState(const State& state, std::string* description) const {
  auto given = [](const CLI::Option* o) { return o && o->count() > 0; };
  LawOverrides o;
  if (given(law_opt_)) o.law = law;
  if (given(shear_opt_)) o.shear_modulus = shear_modulus;
  if (given(poisson_opt_)) o.poisson = poisson;
  if (given(epsilon_opt_)) o.epsilon = epsilon;
  LawSource from;
  const ContactLaw out = LawForState(state, o, &from);
  if (description) {
    const char* source = from == LawSource::kLawLine     ? "from the file's law line"
                         : from == LawSource::kProvenance ? "from the file's provenance"
                         : RecordedLaw(state.meta)                ? "from the command line"
                                                                  : "defaults / command line";
    *description = out.Describe() + ", " + source;
  }
  return out;
}

void SoftArgs::AddTo(CLI::App* c) {
  c->add_option("--law", law, "Contact law: hertz (default) or harmonic");
  c->add_option("--shear-modulus", shear_modulus, "Grain shear modulus G [Pa] (default 29e9, glass)");
  c->add_option("--poisson", poisson, "Grain Poisson ratio (default 0.2)");
  c->add_option("--epsilon", epsilon, "Harmonic law energy scale [J] (default 1e-9)");
  c->add_option("--minimizer", minimizer, "lbfgs (ours, default), nlopt (NLopt's L-BFGS) or fire (FIRE 2.0)");
  c->add_option("--force-tol", force_tolerance, "Converged when max |F| / <F_n> is below this (default 1e-12)");
  c->add_option("--max-step", max_step, "Largest affine compression step in phi")->capture_default_str();
  c->add_option("--max-strain-step", max_strain_step, "Largest step of the z strain 1 - Lz/Lz0 for --sigma-zz (default 1e-3)");
  c->add_option("--pressure-tol", pressure_tolerance, "Relative tolerance on a target pressure or sigma_zz (default 1e-6)");
  c->add_option("--relax-cell", relax_cell,
                "Cell strains relaxed with the positions: none (default), shape (the five shape strains at fixed "
                "volume; all six at a --pressure target), all (all six strains: --pressure only). Small periodic "
                "packings in a fixed cell are often unstable to some shear; with the shape relaxed they are not");
  c->add_option("--force-threads", force_threads,
                "Threads of the soft stage's force loop, in [1, 256] (default 1; results are bit-identical for any count)");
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

ContactLaw SoftArgs::Law() const { return LawFromOptions(law, shear_modulus, poisson, epsilon); }


MinimizerOptions SoftArgs::Minimizer() const {
  MinimizerOptions m = ProtocolMinimizerDefaults();
  if (minimizer == "fire") m.method = MinimizerOptions::Method::kFire;
  else if (minimizer == "lbfgs") m.method = MinimizerOptions::Method::kLbfgs;
  else if (minimizer == "nlopt") m.method = MinimizerOptions::Method::kNlopt;
  else throw Error("--minimizer '" + minimizer + "': use lbfgs, fire or nlopt");
  m.force_tolerance = force_tolerance;
  if (force_threads < 1 || force_threads > 256)
    throw Error("--force-threads must be in [1, 256] (got " + std::to_string(force_threads) + ")");
  m.threads = force_threads;
  m.cache = cache;
  if (relax_cell == "shape" || relax_cell == "all") m.relax_cell = MinimizerOptions::CellRelax::kShape;
  else if (relax_cell != "none") throw Error("--relax-cell '" + relax_cell + "': use none, shape or all");
  std::string why;
  if (!m.IsValid(&why)) throw Error("minimizer: " + why);
  return m;
}

nlohmann::json SoftArgs::ToJson() const {
  return {{"law", law},           {"shear_modulus_pa", shear_modulus}, {"poisson", poisson},
          {"epsilon_j", epsilon}, {"minimizer", minimizer},           {"force_tolerance", force_tolerance},
          {"max_step", max_step}, {"max_strain_step", max_strain_step},
          {"pressure_tolerance", pressure_tolerance}, {"force_threads", force_threads},
          {"relax_cell", relax_cell}};
}

SoftArgs SoftArgs::FromJson(const nlohmann::json& j) {
  SoftArgs a;
  a.law = j.at("law").get<std::string>();
  a.shear_modulus = j.at("shear_modulus_pa").get<double>();
  a.poisson = j.at("poisson").get<double>();
  a.epsilon = j.at("epsilon_j").get<double>();
  a.minimizer = j.at("minimizer").get<std::string>();
  a.force_tolerance = j.at("force_tolerance").get<double>();
  a.max_step = j.at("max_step").get<double>();
  a.max_strain_step = j.at("max_strain_step").get<double>();
  a.pressure_tolerance = j.at("pressure_tolerance").get<double>();
  a.force_threads = j.at("force_threads").get<int>();
  a.relax_cell = j.value("relax_cell", std::string("none"));  // (absent before triclinic cells)
  return a;
}

void SoftArgs::CheckRelaxCell(bool pressure_target, bool sigma_zz_target) const {
  if (relax_cell == "all" && !pressure_target)
    throw Error("--relax-cell all needs a --pressure target (at a prescribed phi, and at the jamming point, the "
                "volume is fixed: use --relax-cell shape)");
  if (relax_cell != "none" && sigma_zz_target)
    throw Error("--relax-cell " + relax_cell + " does not combine with --sigma-zz (the uniaxial protocol "
                "prescribes the lateral cell)");
}



FrictionalOptions FrictionalFromArgs(const SoftArgs& soft, double mu, bool force_tol_given) {
  if (!(mu >= 0.0) || !std::isfinite(mu))
    throw Error("--friction must be a finite Coulomb coefficient >= 0 (got " + std::to_string(mu) + ")");
  if (soft.law != "hertz") throw Error("--friction needs --law hertz (the harmonic law has no tangential stiffness)");
  if (soft.relax_cell != "none") throw Error("--friction: --relax-cell is frictionless only");
  FrictionalOptions fo;
  fo.material = soft.Law().material;
  fo.material.friction = mu;
  if (force_tol_given) fo.force_tolerance = soft.force_tolerance;
  // --minimizer: our L-BFGS (the default) or FIRE 2.0 on the frozen problems; NLopt has no
  // frictional counterpart.
  if (soft.minimizer == "lbfgs") fo.method = FrictionalOptions::Method::kLbfgs;
  else if (soft.minimizer == "fire") fo.method = FrictionalOptions::Method::kFire;
  else throw Error("--minimizer '" + soft.minimizer + "' with --friction: use lbfgs (default) or fire");
  std::string why;
  if (!fo.IsValid(&why)) throw Error("--friction: " + why);
  if (!(soft.max_step > 0.0 && soft.max_step <= 0.1)) throw Error("--max-step must be in (0, 0.1]");
  if (!(soft.pressure_tolerance > 0.0 && soft.pressure_tolerance < 1.0))
    throw Error("--pressure-tol must be in (0, 1)");
  return fo;
}

FrictionalSummary RunFrictionalTarget(const SoftArgs& soft, const FrictionalOptions& fo, double phi, double pressure,
                                      double sigma_zz, State& state, Reporter* reporter, nlohmann::json& opts) {
  if (pressure > 0.0) {
    opts["target_pressure_pa"] = pressure;
    return FrictionalCompressToPressure(fo, pressure, soft.pressure_tolerance, soft.max_step, state, reporter);
  }
  if (sigma_zz > 0.0) {
    opts["target_sigma_zz_pa"] = sigma_zz;
    return FrictionalCompressToSigmaZz(fo, sigma_zz, soft.pressure_tolerance, soft.max_step, state, reporter);
  }
  opts["target_phi"] = phi;
  return FrictionalCompressToPhi(fo, phi, soft.max_step, state, reporter);
}

CompressionSummary RunSoftTarget(const SoftArgs& soft, double phi, double pressure, double sigma_zz,
                                 State& state, Reporter* reporter, nlohmann::json& opts) {
  soft.CheckRelaxCell(pressure > 0.0, sigma_zz > 0.0);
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


CompressionSummary RunJammingPoint(const SoftArgs& soft, double phi_tol, State& state, Reporter* reporter,
                                   nlohmann::json& opts, nlohmann::json* jamming_point) {
  soft.CheckRelaxCell(false, false);
  JammingPointOptions jo;
  jo.phi_tolerance = phi_tol;
  jo.law = soft.Law();
  jo.minimizer = soft.Minimizer();
  opts["locate_phi_c"] = true;
  opts["phi_tolerance"] = phi_tol;
  const double phi0 = state.packing.PackingFraction();
  const JammingPointSummary j = LocateJammingPoint(jo, state, reporter);
  Log(j.BriefReport());
  // The figures of the returned packing (just above phi_c), as for the other targets.
  CompressionSummary s = RunSoftTarget(soft, state.packing.PackingFraction(), 0.0, 0.0, state, nullptr, opts);
  s.phi_initial = phi0;  // the input's, not the zero-step summary's (the returned packing's)
  s.termination = j.termination;
  s.message = j.message;
  s.minimizations += j.minimizations;
  s.iterations += j.iterations;
  s.wall_seconds += j.wall_seconds;
  s.minimize_seconds += j.minimize_seconds;
  if (jamming_point) *jamming_point = JammingPointJson(j);
  return s;
}


std::string ShearHint(const JammingVerdict& v, const SoftArgs& soft) {
  if (!v.jammed || !v.stability_tested || v.shear_stable || soft.relax_cell != "none") return "";
  return "hint: small periodic packings in a fixed cell are often unstable to some shear; --relax-cell shape "
         "relaxes the cell's shape with the grains and gives a shear-stable packing";
}

int CellStrainsOf(const nlohmann::json& meta) {
  for (const char* path : {"/options/relax_cell", "/options/soft/relax_cell"}) {
    const nlohmann::json::json_pointer p(path);
    if (meta.contains(p) && meta.at(p).is_string())
      return meta.at(p).get<std::string>() == "none" ? 0 : kCellShapeStrains;
  }
  return 0;
}



bool StateModuliRequest::IsValid(std::string* why) const {
  std::string w;
  if (!options.IsValid(&w)) {
  } else if (friction_given && !(friction >= 0.0 && std::isfinite(friction))) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", friction);
    w = std::string("--friction must be a finite Coulomb coefficient >= 0 (got ") + buf + ")";
  } else if (min_contacts < -1) {
    w = "--min-contacts " + std::to_string(min_contacts) + ": must be >= 0";
  } else {
    return true;
  }
  if (why) *why = w;
  return false;
}

StateModuliResult ComputeStateModuli(const StateModuliRequest& request, const State& state, const ContactLaw& law,
                                     const std::string& law_text, const std::string& name) {
  StateModuliResult r;
  {
    std::string why;
    if (!request.IsValid(&why)) throw Error(why);
  }
  ModuliOptions o = request.options;
  o.law = law;
  o.require_equilibrium = false;  // checked here, with the command-line wording
  const bool frictional = request.friction_given || HasTangentialForces(state);
  char buf[64];
  if (frictional) {
    double mu = request.friction;
    if (!request.friction_given) {
      if (state.law && state.law->material.friction > 0.0)
        mu = state.law->material.friction;  // the state file's law line
      else if (state.meta.contains("options") && state.meta["options"].is_object() &&
          state.meta["options"].contains("friction") && state.meta["options"]["friction"].is_number())
        mu = state.meta["options"]["friction"].get<double>();
      else
        throw Error(name + ": a frictional state (its contacts carry tangential forces) whose file names no "
                    "friction coefficient: give --friction MU");
    }
    if (law.kind != ContactLaw::kHertz)
      throw Error(name + ": a frictional state needs the Hertz law (Mindlin springs); got " + law_text);
    FrictionalOptions fo;
    fo.material = law.material;
    fo.material.friction = mu;
    o.min_contacts = request.min_contacts >= 0 ? request.min_contacts : 2;
    std::snprintf(buf, sizeof buf, "%.6g", mu);
    r.law_text = law_text + ", friction mu = " + buf;
    r.frictional_contacts = FrictionalContacts(fo, state);
    r.friction = mu;
    r.min_contacts = o.min_contacts;
    const std::vector<FrictionalContact>& contacts = r.frictional_contacts;
    r.residual = FrictionalResidual(contacts, state.packing.size());
    std::snprintf(buf, sizeof buf, "%.3g", r.residual);
    if (r.residual > o.max_residual) {
      std::ostringstream m;
      m << name << ": the state is not in force and torque balance: residual max(|F_i|, |T_i|/R_i)/<F_n> = " << buf
        << " exceeds --max-residual " << o.max_residual;
      if (!request.force) {
        m << " (equilibrate it first, e.g. jampack compress --friction MU; or pass --force to compute approximate "
             "moduli anyway)";
        throw Error(m.str());
      }
      r.forced = true;
      r.warning = m.str();
    }
    std::unique_ptr<PinnedFactor> factor;
    r.summary = ComputeFrictionalModuliFromContacts(o, mu, contacts, state.packing.size(), state.packing.box.Volume(),
                                                    state.packing.PackingFraction(),
                                                    request.keep_factor ? &factor : nullptr);
    r.factor = std::move(factor);
    r.verdict = AssessFrictionalState(state, law, mu, {}, &r.summary);
    return r;
  }
  o.min_contacts = request.min_contacts >= 0 ? request.min_contacts : 4;
  r.law_text = law_text;
  r.contacts = ForceContacts(state.packing, law);
  r.residual = ResidualForce(r.contacts, state.packing.size());
  if (r.residual > o.max_residual) {
    std::snprintf(buf, sizeof buf, "%.3g", r.residual);
    std::ostringstream m;
    m << name << ": the state is not in force balance: residual max|F_i|/<F_n> = " << buf << " exceeds --max-residual "
      << o.max_residual;
    if (!request.force) {
      m << " (minimise it first, e.g. jampack compress; or pass --force to compute approximate moduli anyway)";
      throw Error(m.str());
    }
    r.forced = true;
    r.warning = m.str();
  }
  std::unique_ptr<PinnedFactor> factor;
  r.summary = ComputeModuliFromContacts(o, r.contacts, state.packing.size(), state.packing.box.Volume(),
                                        state.packing.PackingFraction(), request.keep_factor ? &factor : nullptr);
  r.factor = std::move(factor);
  // The verdict's stability test takes these moduli when it would have computed the same ones
  // (its options are the defaults): one factorisation of the Hessian fewer.
  const bool same = SameModuliResult(o, VerdictModuliOptions(law));
  r.verdict = StateVerdict(state.packing, law, std::nan(""), CellStrainsOf(state.meta), same ? &r.summary : nullptr);
  return r;
}

// The hard-sphere stage's figures (JSON summary and, without timings, the output's header).

LowestModesOptions ModesOptions(long long k, int min_contacts) {
  if (k < 0) throw Error("--modes " + std::to_string(k) + ": must be >= 0 (0 = no eigenvalues)");
  LowestModesOptions mo;
  mo.k = k > 0 ? static_cast<int>(k) : 1;
  mo.min_contacts = min_contacts >= 0 ? min_contacts : 4;
  std::string why;
  if (!mo.IsValid(&why)) throw Error(why);
  return mo;
}

LowestModesSummary StateLowestModes(const StateModuliResult& res, LowestModesOptions options, std::size_t n) {
  if (res.summary.frictional) {
    options.min_contacts = res.min_contacts;
    return LowestFrictionalModes(options, res.friction, res.frictional_contacts, n, res.factor.get());
  }
  return LowestModesFromContacts(options, res.contacts, n, "contact law (" + res.law_text + ")", res.factor.get());
}



SimpleShearOptions ShearFromArgs(const std::string& spec, int steps, const SoftArgs& soft) {
  SimpleShearOptions so;
  const std::size_t colon = spec.find(':');
  char* end = nullptr;
  so.plane = spec.substr(0, colon);
  so.strain = colon == std::string::npos ? std::nan("") : std::strtod(spec.c_str() + colon + 1, &end);
  if (colon == std::string::npos || end == spec.c_str() + colon + 1 || *end != '\0')
    throw Error("--shear '" + spec + "': use PLANE:GAMMA, e.g. xz:1e-3 (plane yz, xz or xy)");
  so.steps = steps;
  so.law = soft.Law();
  so.minimizer = soft.Minimizer();
  if (soft.relax_cell != "none")
    throw Error("--shear prescribes the cell: it does not combine with --relax-cell " + soft.relax_cell);
  std::string why;
  if (!so.IsValid(&why)) throw Error("--shear: " + why);
  return so;
}


void SetOutputMeta(State& state, const nlohmann::json& input_meta, const nlohmann::json& provenance,
                   const nlohmann::json& opts, const nlohmann::json& summary) {
  state.meta = nlohmann::json::object();
  state.meta["provenance"] = provenance;
  if (input_meta.contains("seed")) state.meta["seed"] = input_meta["seed"];
  state.meta["options"] = opts;
  state.meta["input_meta"] = input_meta;
  state.meta["compress"] = WithoutTimings(summary);
}

// --friction MU --sigma-zz S1,S2,...: the paper's uniaxial protocol quasi-statically, one
// equilibrium per target in the order given, each written as DIR/target-KK.jpk (atomically, as it
// is reached) with a row of DIR/ramp.csv (rewritten atomically after each target) and
// DIR/ramp.json at the end. A target not reached stops the run: its last state goes to
// DIR/target-KK.failed.jpk, the targets before it stay, exit 1.
nlohmann::json RunFrictionalRamp(const SoftArgs& soft, FrictionalOptions fo, double mu,
                                 const std::vector<double>& sigma_zz, const std::string& output, State& state,
                                 nlohmann::json opts, nlohmann::json provenance, Reporter* reporter,
                                 double checkpoint_every, bool resume, nlohmann::json* failed_json) {
  namespace fs = std::filesystem;
  const fs::path dir(output);
  const std::string checkpoint = (dir / "checkpoint.jpk").string();
  std::error_code ec;
  if (resume && !fs::exists(checkpoint, ec))
    throw Error("--resume: " + output + ": no checkpoint.jpk of an interrupted ramp to resume from");
  if (!resume && fs::exists(checkpoint, ec))
    throw Error("-o " + output + ": holds checkpoint.jpk of an interrupted ramp; add --resume to continue it, or "
                "remove the file");
  fs::create_directories(dir);
  opts["target_sigma_zz_pa"] = sigma_zz;
  const nlohmann::json input_meta = state.meta;
  const ContactLaw law = soft.Law();
  const std::vector<std::string> columns = {
      "target [1]",         "target_sigma_zz [Pa]", "sigma_zz [Pa]",     "sigma_xx [Pa]",  "sigma_yy [Pa]",
      "pressure [Pa]",      "phi [1]",              "z_mean [1]",        "z_nonrattler [1]", "rattlers [1]",
      "contacts [1]",       "sliding [1]",          "max_mobilisation [1]", "residual_force [1]", "residual_torque [1]",
      "dissipated [J]",     "increments [1]",       "fire_steps [1]",    "seconds [s]"};
  const std::vector<std::string> comments = {
      "jampack compress --friction " + std::to_string(mu) + " --sigma-zz ramp (quasi-static, uniaxial: Lz and z "
      "strained only); one row per target, stress with the tangential forces, compressive positive; rattlers: fewer "
      "than 2 contacts",
      "options: " + opts.dump()};
  std::vector<std::vector<double>> rows;
  nlohmann::json targets = nlohmann::json::array();
  double dissipated = 0.0;
  std::size_t first = 0;
  bool resume_target = false;  // the checkpoint is a snapshot inside target `first`
  if (resume) {
    State ck = ReadAnyState(checkpoint);
    if (!ck.meta.is_object() || !ck.meta.contains("ramp_checkpoint"))
      throw Error(checkpoint + ": not a checkpoint of a frictional --sigma-zz ramp (no ramp_checkpoint in its header)");
    const nlohmann::json r = ck.meta["ramp_checkpoint"];
    if (r.value("options", nlohmann::json()) != opts)
      throw Error("--resume: " + checkpoint + " was written by a ramp with other options or targets; resume with the "
                  "interrupted run's command line");
    try {
      first = r.at("next").get<std::size_t>();
      rows = r.at("rows").get<std::vector<std::vector<double>>>();
      targets = r.at("targets");
      dissipated = r.at("dissipated").get<double>();
      provenance = r.at("provenance");
    } catch (const nlohmann::json::exception& e) {
      throw Error(checkpoint + ": malformed ramp checkpoint (" + std::string(e.what()) + ")");
    }
    if (first >= sigma_zz.size() || rows.size() != first)
      throw Error(checkpoint + ": malformed ramp checkpoint (target " + std::to_string(first) + ")");
    resume_target = ck.meta.contains("frictional_protocol");
    ck.meta.erase("ramp_checkpoint");
    ck.meta = resume_target ? nlohmann::json{{"frictional_protocol", ck.meta["frictional_protocol"]}}
                            : nlohmann::json::object();
    state = std::move(ck);
    Log("resuming the ramp from " + checkpoint + " at target " + std::to_string(first) +
        (resume_target ? " (inside it)" : ""));
  }
  nlohmann::json progress;
  auto set_progress = [&](std::size_t next) {
    progress = {{"options", opts},   {"provenance", provenance},   {"next", next},
                {"rows", rows},      {"targets", targets},         {"dissipated", dissipated}};
  };
  // The checkpoint file: the ramp's progress under meta.ramp_checkpoint (options, provenance, the
  // next target, the rows and target summaries so far, the dissipated work), and during a target
  // the frictional stage's snapshot of it (meta.frictional_protocol).
  CheckpointFileWriter writer(reporter, checkpoint, [&progress](nlohmann::json& meta) { meta["ramp_checkpoint"] = progress; });
  fo.checkpoint_seconds = checkpoint_every;
  for (std::size_t k = first; k < sigma_zz.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "target-%02zu", k);
    const double target = sigma_zz[k];
    set_progress(k);
    fo.resume = resume_target && k == first;
    FrictionalSummary s =
        FrictionalCompressToSigmaZz(fo, target, soft.pressure_tolerance, soft.max_step, state, &writer);
    Log(std::string(name) + ": " + s.BriefReport());
    dissipated += s.dissipated;
    const JammingVerdict verdict = AssessFrictionalState(state, law, mu);
    nlohmann::json row = FrictionalSummaryJson(s);
    row["target"] = k;
    row["target_sigma_zz_pa"] = target;
    AddVerdict(row, verdict);
    State out = state;
    SetOutputMeta(out, input_meta, provenance, opts, row);
    if (s.termination != Termination::kConverged) {
      const std::string failed = (dir / (std::string(name) + ".failed.jpk")).string();
      WriteState(out, failed, FileFormat::kNative);
      targets.push_back(row);
      if (failed_json) *failed_json = nlohmann::json{{"targets", targets}, {"failed", true}};
      throw Error("target " + std::to_string(k) + " (sigma_zz = " + std::to_string(target) + " Pa) not reached (" +
                  TerminationName(s.termination) + "): " + s.message + "; its last state was written to " + failed +
                  ", the targets before it stay in " + output);
    }
    const std::string path = (dir / (std::string(name) + ".jpk")).string();
    WriteState(out, path, FileFormat::kNative);
    Log(std::string(name) + ": " + verdict.line);
    Log("wrote " + path);
    const FrictionalReport& r = s.report;
    rows.push_back({double(k), target, r.stress(2, 2), r.stress(0, 0), r.stress(1, 1), r.pressure, r.phi, r.z,
                    r.z_nonrattler, double(r.rattlers), double(r.contacts), double(r.sliding), r.max_mobilisation,
                    r.residual_force, r.residual_torque, s.dissipated, double(s.increments), double(s.iterations),
                    s.seconds});
    WriteCsvTable((dir / "ramp.csv").string(), comments, columns, rows);
    row["state"] = path;
    targets.push_back(row);
    if (k + 1 < sigma_zz.size()) {  // the next target starts from this one's state
      set_progress(k + 1);
      State snap = state;
      snap.meta = nlohmann::json::object();
      writer.OnCheckpoint(snap);
    }
  }
  RemoveWithTemporaries(checkpoint);  // the ramp completed
  nlohmann::json js = {{"provenance", provenance}, {"options", opts},       {"friction", mu},
                       {"n", state.packing.size()}, {"targets", targets},     {"dissipated_j", dissipated},
                       {"failed", false},           {"table", (dir / "ramp.csv").string()}};
  WriteFileAtomic((dir / "ramp.json").string(), [&](std::ostream& o) { o << js.dump(2) << "\n"; });
  Log("wrote " + (dir / "ramp.csv").string() + ", " + (dir / "ramp.json").string());
  return js;
}

}  // namespace jampack::app
