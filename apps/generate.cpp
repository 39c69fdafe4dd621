// jampack generate (apps/generate.h) without its command line (cmd_generate.cpp): random gas ->
// Lubachevsky-Stillinger growth to a target phi or to jamming -> the soft or frictional stage.
#include "generate.h"
#include "common.h"
#include "jampack/core/error.h"
#include "jampack/core/limits.h"
#include "jampack/core/size_distribution.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"
#include "jampack/soft/frictional.h"
#include "soft_options.h"

#include <cmath>
#include <filesystem>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

namespace jampack::app {
namespace {

namespace fs = std::filesystem;


// Every option that shapes the result, for checkpoints: --resume continues with exactly these.
nlohmann::json ArgsJson(const GenerateArgs& a) {
  return {{"n", a.n}, {"phi", a.phi}, {"jam", a.jam}, {"rate", a.rate}, {"seed", a.seed},
          {"size_dist", a.size_dist}, {"radius", a.radius}, {"radii_file", a.radii_file}, {"from", a.from},
          {"initial_phi", a.initial_phi}, {"jam_pressure", a.jam_pressure}, {"max_events", a.max_events},
          {"max_seconds", a.max_seconds}, {"max_time", a.max_time}, {"gap_tol", a.gap_tol},
          {"slowdown", {a.slowdown_pressure, a.slowdown_exponent, a.slowdown_floor, a.slowdown_end}},
          {"pressure", a.pressure}, {"sigma_zz", a.sigma_zz}, {"soft", a.soft.ToJson()},
          {"hard_sphere_only", a.hard_only}, {"phi_tol", a.phi_tol}, {"friction", a.friction},
          {"friction_start_phi", a.friction_start_phi}};
}

// The options of an interrupted run from its checkpoint; the output, JSON and checkpoint
// settings stay those of the resuming command line.
GenerateArgs ArgsFromCheckpoint(const GenerateArgs& now, const nlohmann::json& j) {
  GenerateArgs a = now;
  a.n = j.at("n").get<long long>();
  a.phi = j.at("phi").get<double>();
  a.jam = j.at("jam").get<bool>();
  a.rate = j.at("rate").get<double>();
  a.seed = j.at("seed").get<std::uint64_t>();
  a.size_dist = j.at("size_dist").get<std::string>();
  a.radius = j.at("radius").get<double>();
  a.radii_file = j.at("radii_file").get<std::string>();
  a.from = j.at("from").get<std::string>();
  a.initial_phi = j.at("initial_phi").get<double>();
  a.jam_pressure = j.at("jam_pressure").get<double>();
  a.max_events = j.at("max_events").get<long long>();
  a.max_seconds = j.at("max_seconds").get<double>();
  a.max_time = j.at("max_time").get<double>();
  a.gap_tol = j.at("gap_tol").get<double>();
  const auto& sd = j.at("slowdown");
  a.slowdown_pressure = sd.at(0).get<double>();
  a.slowdown_exponent = sd.at(1).get<double>();
  a.slowdown_floor = sd.at(2).get<double>();
  a.slowdown_end = sd.at(3).get<double>();
  a.pressure = j.at("pressure").get<double>();
  a.sigma_zz = j.at("sigma_zz").get<double>();
  a.soft = SoftArgs::FromJson(j.at("soft"));
  a.hard_only = j.at("hard_sphere_only").get<bool>();
  a.phi_tol = j.at("phi_tol").get<double>();
  a.friction = j.value("friction", std::vector<double>());
  a.friction_start_phi = j.value("friction_start_phi", 0.55);
  return a;
}

// A completed run's checkpoint is of no further use (as for compress and dem): the file, the
// shared hard-sphere packing of a list of coefficients (FILE.hard.jpk) and any temporaries a
// kill left (the soft stage's FILE.d goes with its cache). Nothing when no checkpoint was asked for.
void RemoveGenerateCheckpoint(const std::string& checkpoint) {
  if (checkpoint.empty()) return;
  RemoveWithTemporaries(checkpoint);
  RemoveWithTemporaries(checkpoint + ".hard.jpk");
}

// Log lines, plus atomic checkpoint files when asked for.
class GenerateReporter : public LogReporter {
 public:
  explicit GenerateReporter(std::string path) : LogReporter(2.0), path_(std::move(path)) {}
  void OnCheckpoint(const State& snapshot) override {
    if (path_.empty()) return;
    WriteState(snapshot, path_, FormatFromPath(path_));
    Log("checkpoint written to " + path_);
  }

 private:
  std::string path_;
};


// --friction MU[,MU...]: the frictional quasi-static stage (soft/frictional.h) from the
// hard-sphere packing at --friction-start-phi to the target (--pressure, --sigma-zz or --phi),
// the Mindlin springs loading from zero at first touch. One coefficient writes -o FILE; several
// start each from the same hard-sphere packing and write DIR/mu-KK.jpk, DIR/friction.csv (one
// row per mu: phi, Z and Z' at the target, i.e. phi_c(mu) and Z_c(mu) at a low target
// pressure) and DIR/friction.json. A coefficient whose target is not reached stops the run: its
// last state goes to OUT.failed.jpk (DIR/mu-KK.failed.jpk), the coefficients before it stay.
// resume: `hard` is the checkpoint's state, stage "frictional": a coefficient's snapshot (with
// meta.frictional_protocol: it continues from there) or, in a list, the start of coefficient
// meta.checkpoint.friction_index; a list's shared hard-sphere packing is then read from
// CHECKPOINT.hard.jpk and the rows done from meta.friction_list. With --checkpoint the stage's
// snapshots go to the checkpoint file, with the hard-sphere figures, and a list writes the
// hard-sphere packing to CHECKPOINT.hard.jpk and a checkpoint at the start of each coefficient.
GenerateResult RunFrictionalStage(const GenerateArgs& a, State hard, const nlohmann::json& hard_json,
                                  const nlohmann::json& provenance, nlohmann::json opts, Reporter* reporter,
                                  bool resume) {
  namespace fs = std::filesystem;
  const bool list = a.friction.size() > 1;
  opts["soft"] = a.soft.ToJson();
  opts.erase("target_phi");  // the hard-sphere stage's: friction_start_phi
  opts["friction_start_phi"] = a.friction_start_phi;
  const std::string hard_file = a.checkpoint.empty() ? "" : a.checkpoint + ".hard.jpk";
  std::size_t first = 0;  // the first coefficient to run
  State snapshot;         // resume: the checkpoint's state
  std::vector<std::vector<double>> rows;
  nlohmann::json runs = nlohmann::json::array();
  if (resume) {
    snapshot = std::move(hard);
    try {
      first = snapshot.meta.at("checkpoint").value("friction_index", std::size_t(0));
      if (list) {
        rows = snapshot.meta.at("friction_list").at("rows").get<std::vector<std::vector<double>>>();
        runs = snapshot.meta.at("friction_list").at("runs");
      }
    } catch (const nlohmann::json::exception& e) {
      throw Error(a.resume + ": malformed frictional checkpoint (" + std::string(e.what()) + ")");
    }
    if (first >= a.friction.size() || (list && rows.size() != first))
      throw Error(a.resume + ": malformed frictional checkpoint (coefficient " + std::to_string(first) + ")");
    if (list) {
      std::error_code ec;
      if (!fs::exists(hard_file, ec))
        throw Error("--resume: " + hard_file + " (the hard-sphere packing every coefficient starts from) is missing");
      hard = ReadAnyState(hard_file);
    } else {
      hard = snapshot;
    }
    Log("continuing the frictional stage from its checkpoint at phi " +
        std::to_string(snapshot.packing.PackingFraction()) + (list ? ", coefficient " + std::to_string(first) : ""));
  } else {
    hard.contacts.clear();  // hard-sphere contacts carry no spring
    Log("hard-sphere stage done at phi " + std::to_string(hard.packing.PackingFraction()) +
        ": the frictional stage takes it to the target");
    if (list && !hard_file.empty()) WriteState(hard, hard_file, FileFormat::kNative);
  }
  const std::vector<std::string> columns = {
      "mu [1]",          "phi [1]",          "pressure [Pa]",  "sigma_zz [Pa]",        "z_mean [1]",
      "z_nonrattler [1]", "rattlers [1]",    "contacts [1]",   "sliding [1]",          "max_mobilisation [1]",
      "residual_force [1]", "residual_torque [1]", "dissipated [J]", "increments [1]", "fire_steps [1]",
      "seconds [s]"};
  State last;  // the last coefficient's state
  if (list) fs::create_directories(a.output);
  // What the stage's snapshots carry (GenerateReporter writes them to the checkpoint file).
  auto checkpoint_meta = [&](State& st, std::size_t k) {
    st.meta["checkpoint"] = {{"stage", "frictional"}, {"friction_index", k}};
    st.meta["hard_sphere"] = hard_json;
    if (list) st.meta["friction_list"] = {{"rows", rows}, {"runs", runs}};
  };
  for (std::size_t k = first; k < a.friction.size(); ++k) {
    const double mu = a.friction[k];
    FrictionalOptions fo = FrictionalFromArgs(a.soft, mu, a.force_tol_given);
    fo.checkpoint_seconds = a.checkpoint.empty() ? 0.0 : a.checkpoint_every;
    const bool from_snapshot = resume && k == first;
    fo.resume = from_snapshot && snapshot.meta.contains("frictional_protocol");
    char name[32];
    std::snprintf(name, sizeof name, "mu-%02zu", k);
    const std::string path = list ? (fs::path(a.output) / (std::string(name) + ".jpk")).string() : a.output;
    State state = from_snapshot ? snapshot : hard;
    if (from_snapshot && !fo.resume) state.meta.erase("frictional_protocol");
    checkpoint_meta(state, k);
    nlohmann::json o = opts;
    o["friction"] = mu;
    o["friction_force_tolerance"] = fo.force_tolerance;
    if (list) Log(std::string(name) + ": mu = " + std::to_string(mu));
    const FrictionalSummary fs_ = RunFrictionalTarget(a.soft, fo, a.phi, a.pressure, a.sigma_zz, state, reporter, o);
    Log((list ? std::string(name) + ": " : std::string()) + fs_.BriefReport());
    nlohmann::json js = FrictionalSummaryJson(fs_);
    js["friction"] = mu;
    const JammingVerdict verdict = AssessFrictionalState(state, a.soft.Law(), mu);
    state.meta = nlohmann::json::object();
    state.meta["provenance"] = provenance;
    state.meta["seed"] = a.seed;
    state.meta["options"] = o;
    state.meta["hard_sphere"] = hard_json;
    state.meta["frictional"] = WithoutTimings(js);
    nlohmann::json out = {{"n", state.packing.size()}, {"seed", a.seed}, {"friction", mu},
                          {"hard_sphere", hard_json},  {"frictional", js}, {"phi", fs_.report.phi},
                          {"pressure", fs_.report.pressure}, {"sigma_zz", fs_.report.stress(2, 2)}};
    AddVerdict(out, verdict);
    out["termination"] = TerminationName(fs_.termination);
    if (a.stopped && a.stopped()) return {std::move(state), out};  // the caller stopped the run
    const bool failed = fs_.termination != Termination::kConverged;
    out["failed"] = failed;
    if (failed) {
      std::string where;
      if (list) {
        const std::string f = (fs::path(a.output) / (std::string(name) + ".failed.jpk")).string();
        WriteState(state, f, FileFormat::kNative);
        where = "; its last state was written to " + f + ", the coefficients before it stay in " + a.output;
        out["output"] = f;
      } else {
        where = WriteFailedState(state, a.output);
        if (where.find(" was written to ") != std::string::npos) out["output"] = FailedPath(a.output);
      }
      runs.push_back(out);
      if (a.json) std::cout << (list ? nlohmann::json{{"runs", runs}, {"failed", true}} : out).dump(2) << std::endl;
      throw Error("frictional stage (mu = " + std::to_string(mu) + ") did not reach its target (" +
                  TerminationName(fs_.termination) + "): " + fs_.message + where);
    }
    Log((list ? std::string(name) + ": " : std::string()) + verdict.line);
    char line[160];
    std::snprintf(line, sizeof line, "%zu of %zu contacts sliding, max |F_t|/(mu F_n) %.6f", fs_.report.sliding,
                  fs_.report.contacts, fs_.report.max_mobilisation);
    Log((list ? std::string(name) + ": " : std::string()) + line);
    if (!path.empty()) {
      WriteState(state, path, FormatFromPath(path));
      Log("wrote " + path + " (with the contacts' tangential history and the grains' rotations)");
      out["output"] = path;
    }
    if (!list) {
      RemoveGenerateCheckpoint(a.checkpoint);
      if (a.json) std::cout << out.dump(2) << std::endl;
      return {std::move(state), out};
    }
    const FrictionalReport& r = fs_.report;
    rows.push_back({mu, r.phi, r.pressure, r.stress(2, 2), r.z, r.z_nonrattler, double(r.rattlers),
                    double(r.contacts), double(r.sliding), r.max_mobilisation, r.residual_force, r.residual_torque,
                    fs_.dissipated, double(fs_.increments), double(fs_.iterations), fs_.seconds});
    const std::vector<std::string> comments = {
        "jampack generate --friction list: one row per Coulomb coefficient, each from the same hard-sphere packing "
        "(seed " + std::to_string(a.seed) + ", phi " + std::to_string(hard.packing.PackingFraction()) +
        ") compressed quasi-statically with friction to the target; stress with the tangential forces, "
        "compressive positive; z_nonrattler without grains of fewer than 2 contacts",
        "options: " + opts.dump()};
    WriteCsvTable((fs::path(a.output) / "friction.csv").string(), comments, columns, rows);
    runs.push_back(out);
    last = std::move(state);
    if (!a.checkpoint.empty() && k + 1 < a.friction.size()) {  // the next coefficient starts from `hard`
      State next = hard;
      checkpoint_meta(next, k + 1);
      reporter->OnCheckpoint(next);
    }
  }
  const nlohmann::json js = {{"provenance", provenance}, {"options", opts},   {"friction", a.friction},
                             {"n", hard.packing.size()}, {"seed", a.seed},   {"hard_sphere", hard_json},
                             {"runs", runs},             {"failed", false},
                             {"table", (fs::path(a.output) / "friction.csv").string()}};
  WriteFileAtomic((fs::path(a.output) / "friction.json").string(), [&](std::ostream& o) { o << js.dump(2) << "\n"; });
  Log("wrote " + (fs::path(a.output) / "friction.csv").string() + ", " +
      (fs::path(a.output) / "friction.json").string());
  RemoveGenerateCheckpoint(a.checkpoint);
  if (a.json) std::cout << js.dump(2) << std::endl;
  return {std::move(last), js};
}


// Up-front checks of the options that do not need the input (ranges in core/limits.h).
void ValidateGenerateArgs(const GenerateArgs& a) {
  char buf[320];
  if (a.from.empty() && a.resume.empty()) {
    CheckParticleCount("--n", a.n);
    if (!std::isfinite(a.radius) || !(a.radius >= limits::kMinRadius && a.radius <= limits::kMaxRadius)) {
      std::snprintf(buf, sizeof buf, "--radius must be in [%g, %g] m (got %g)", limits::kMinRadius,
                    limits::kMaxRadius, a.radius);
      throw Error(buf);
    }
    if (!(a.initial_phi > 0.0 && a.initial_phi <= 0.3))
      throw Error("--initial-phi must be in (0, 0.3] (got " + std::to_string(a.initial_phi) + ")");
  } else if (a.n_given) {
    throw Error("--n cannot be used with --from or --resume (the input fixes N)");
  }
  if (!std::isfinite(a.rate) || !(a.rate >= 0.0 && a.rate <= limits::kMaxGrowthRate)) {
    std::snprintf(buf, sizeof buf,
                  "--rate must be in [0, %g] (got %g): faster growth is outside what the Lubachevsky-Stillinger "
                  "method is valid for",
                  limits::kMaxGrowthRate, a.rate);
    throw Error(buf);
  }
  if (!std::isfinite(a.jam_pressure) || !(a.jam_pressure > 0.0 && a.jam_pressure <= limits::kMaxJamPressure)) {
    std::snprintf(buf, sizeof buf,
                  "--jam-pressure must be in (0, %g] (got %g): higher reduced pressures are below the round-off of "
                  "the gaps and are never reached",
                  limits::kMaxJamPressure, a.jam_pressure);
    throw Error(buf);
  }
  // (With --resume the options, and so whether -o is a file or a directory, come from the
  // checkpoint: RunGenerate checks it then.)
  if (!a.output.empty() && a.friction.size() <= 1 && a.resume.empty()) CheckOutputFile("-o", a.output);
  if (!a.checkpoint.empty()) {
    CheckCheckpointFile(a.checkpoint, a.output);  // removed when the run completes: not -o
  }
}

// --friction: every coefficient and the frictional stage's options checked before the
// hard-sphere stage runs.
void ValidateFriction(const GenerateArgs& a) {
  for (double mu : a.friction)
    if (!(mu >= 0.0) || !std::isfinite(mu))
      throw Error("--friction must be a finite Coulomb coefficient >= 0 (got " + std::to_string(mu) + ")");
  if (!a.Frictional()) return;  // --friction 0: the frictionless soft stage
  for (double mu : a.friction) FrictionalFromArgs(a.soft, mu, a.force_tol_given);
  if (a.hard_only) throw Error("--friction cannot be used with --hard-sphere-only");
  if (a.pressure <= 0.0 && a.sigma_zz <= 0.0 && a.phi <= 0.0)
    throw Error("--friction needs a target: --pressure, --sigma-zz or --phi (a low --pressure, e.g. 1e3 Pa, gives phi "
                "and Z just above the frictional jamming point)");
  if (!(a.friction_start_phi > 0.0 && a.friction_start_phi <= 0.6))
    throw Error("--friction-start-phi must be in (0, 0.6] (got " + std::to_string(a.friction_start_phi) + ")");
  if (a.phi > 0.0 && a.phi <= a.friction_start_phi)
    throw Error("--phi " + std::to_string(a.phi) + " must be above --friction-start-phi " +
                std::to_string(a.friction_start_phi));
  if (a.friction.size() > 1) {
    if (a.output.empty()) throw Error("--friction with several coefficients writes a directory: give -o DIR");
    CheckOutputDirectory("-o", a.output);
  }
}

}  // namespace

void ValidateGenerate(GenerateArgs& a) {
  if (a.phi == 0.0) a.jam = true;
  if (!(a.checkpoint_every > 0.0)) throw Error("--checkpoint-every must be > 0 [s]");
  if (a.pressure < 0.0 || !std::isfinite(a.pressure)) throw Error("--pressure must be a finite pressure > 0 [Pa]");
  if (a.sigma_zz < 0.0 || !std::isfinite(a.sigma_zz)) throw Error("--sigma-zz must be a finite stress > 0 [Pa]");
  if ((a.phi > 0.0) + (a.pressure > 0.0) + (a.sigma_zz > 0.0) > 1)
    throw Error("give at most one of --phi, --pressure and --sigma-zz");
  if (a.hard_only && (a.pressure > 0.0 || a.sigma_zz > 0.0 || a.phi > 0.0))
    throw Error("--hard-sphere-only ends after the hard-sphere stage: it cannot be used with --phi, --pressure or "
                "--sigma-zz");
  if (!(a.phi_tol > 0.0 && a.phi_tol <= 1e-2)) throw Error("--phi-tol must be in (0, 1e-2]");
  if (a.friction_start_phi_given && !a.friction_given) throw Error("--friction-start-phi goes with --friction");
  if (a.friction_given) ValidateFriction(a);
  a.soft.Law();  // validate before the (long) hard-sphere stage
  a.soft.Minimizer();
  if (!a.hard_only) a.soft.CheckRelaxCell(a.pressure > 0.0, a.sigma_zz > 0.0);
  // Where the hard spheres stop when they jam (--jam-pressure and --gap-tol not given). A
  // hard-sphere packing that is the output ends at reduced pressure 1e12, contacts within 1e-9
  // of the diameter. One that a soft stage takes further (it finds its own jamming point, or
  // the stress or phi target) ends at 1e6, with contacts within 1e-4: the other half of the
  // events, from 1e6 to 1e12 (N = 1000: 2.6e6 of 5.2e6, 2 of the 4 s), only narrow gaps the soft
  // stage closes anyway. (At 1e6, a gap tolerance of 1e-4 gives about the contact network of
  // 1e-9 at 1e12: seed 1, N = 1000, excess -59 against -119; 1e-3 counts hyperstatic.)
  const bool hand_over = a.jam_pressure == 0.0 && !a.hard_only;  // automatic, and a soft stage follows
  if (a.jam_pressure == 0.0) a.jam_pressure = hand_over ? 1e6 : 1e12;
  if (a.gap_tol == 0.0) a.gap_tol = hand_over ? 1e-4 : 1e-9;
  if (!std::isfinite(a.gap_tol) || !(a.gap_tol > 0.0 && a.gap_tol < 0.1))
    throw Error("--gap-tol must be in (0, 0.1) (got " + std::to_string(a.gap_tol) + ")");
  ValidateGenerateArgs(a);
}

GenerateResult RunGenerate(GenerateArgs a) {
  // --resume: the checkpoint holds the packing, the engine state or the finished hard-sphere
  // stage, the original options and provenance; the run continues to the same bytes as the
  // uninterrupted one.
  State ck;
  const bool resume = !a.resume.empty();
  bool resume_soft = false;  // the checkpoint was written after the hard-sphere stage
  bool resume_frictional = false;  // ... by the frictional stage (a snapshot it continues from)
  if (resume) {
    ck = ReadAnyState(a.resume);
    const auto& m = ck.meta;
    if (!m.contains("generate_args") || !m.contains("options") || !m.contains("provenance") ||
        !m.contains("checkpoint") || !m["checkpoint"].is_object())
      throw Error(a.resume + ": not a checkpoint of `jampack generate` of this version (no generate_args, options, "
                  "provenance or checkpoint in its header)");
    const std::string stage = m["checkpoint"].value("stage", std::string());
    if (stage == "soft") resume_soft = true;
    else if (stage == "frictional" && m.contains("hard_sphere"))
      resume_frictional = true;
    else if (stage != "hard-sphere" || !m.contains("hard_sphere_engine"))
      throw Error(a.resume + ": checkpoint of an unknown stage '" + stage + "'");
    if (!resume_soft && !resume_frictional && m["checkpoint"].value("events", 0LL) <= 0)
      throw Error(a.resume + ": malformed checkpoint (no events)");
    try {
      a = ArgsFromCheckpoint(a, m["generate_args"]);
    } catch (const nlohmann::json::exception& e) {
      throw Error(a.resume + ": malformed generate_args in the checkpoint header (" + std::string(e.what()) + ")");
    }
    if (a.checkpoint.empty()) a.checkpoint = a.resume;
    if (!a.output.empty()) {
      if (a.friction.size() > 1) CheckOutputDirectory("-o", a.output);
      else CheckOutputFile("-o", a.output);
    }
    Log("resuming from " + a.resume + " (" + stage + " stage" +
        (resume_soft || resume_frictional ? ")"
                                          : ", " + std::to_string(m["checkpoint"].value("events", 0LL)) + " events)"));
  }
  HardSphereOptions o;
  o.growth_rate = a.rate;
  // Hard spheres grow to the target phi or until they jam, whichever comes first; the soft
  // stage (Hertz by default) takes over for a pressure target or a phi beyond jamming.
  // With friction they grow to --friction-start-phi, a loose packing below any frictional
  // jamming point, and the frictional stage takes it to the target.
  const bool frictional = a.Frictional();
  o.target_phi = frictional ? a.friction_start_phi : a.jam ? 0.0 : a.phi;
  o.jam_pressure = a.jam_pressure;
  o.max_events = a.max_events;
  o.max_wall_seconds = a.max_seconds;
  o.max_time = a.max_time;
  o.contact_gap_tolerance = a.gap_tol;
  o.slowdown_pressure = a.slowdown_pressure;
  o.slowdown_exponent = a.slowdown_exponent;
  o.slowdown_floor = a.slowdown_floor;
  o.slowdown_end_pressure = a.slowdown_end;
  o.seed = a.seed;
  o.checkpoint_seconds = a.checkpoint.empty() ? 0.0 : a.checkpoint_every;
  std::string why;
  if (!o.IsValid(&why)) throw Error(why);

  State state;
  nlohmann::json opts;
  if (resume) {
    state = ck;
    opts = ck.meta["options"];
  } else if (!a.from.empty()) {
    state = a.from_state ? *a.from_state : ReadAnyState(a.from);
    {
      const double ratio = state.packing.MaxRadius() / state.packing.MinRadius();
      if (!(ratio <= limits::kMaxSizeRatio)) {
        char buf[256];
        std::snprintf(buf, sizeof buf,
                      ": size ratio max/min radius %.4g (radii %.4g to %.4g m) is above %g, the largest the "
                      "hard-sphere engine handles",
                      ratio, state.packing.MinRadius(), state.packing.MaxRadius(), limits::kMaxSizeRatio);
        throw Error(a.from + buf);
      }
    }
    if (frictional && o.target_phi <= state.packing.PackingFraction())
      throw Error(a.from + ": its phi " + std::to_string(state.packing.PackingFraction()) +
                  " is not below --friction-start-phi " + std::to_string(a.friction_start_phi) +
                  " (a denser input goes to the frictional stage with `jampack compress --friction`)");
    if (o.target_phi > 0.0 && o.target_phi <= state.packing.PackingFraction())
      throw Error("--phi " + std::to_string(a.phi) + " is not above the input's phi " +
                  std::to_string(state.packing.PackingFraction()));
    opts["from"] = a.from;
    opts["from_n"] = state.packing.size();  // logged with the summary, after validation
  } else {
    if (a.n <= 0) throw Error("--n must be a positive number of spheres (got " + std::to_string(a.n) + ")");
    if (!(a.radius > 0.0) || !std::isfinite(a.radius)) throw Error("--radius must be finite and > 0 [m]");
    SizeDistribution dist;
    if (!a.radii_file.empty()) {
      dist.kind = SizeDistribution::Kind::kList;
      dist.radii = ReadRadiiFile(a.radii_file);
      std::string why;
      if (!dist.IsValid(&why)) throw Error("--radii-file " + a.radii_file + ": " + why);
    } else {
      dist = SizeDistribution::Parse(a.size_dist, a.radius);
    }
    if (dist.kind == SizeDistribution::Kind::kMonodisperse && a.phi >= M_PI / std::sqrt(18.0))
      throw Error("--phi " + std::to_string(a.phi) +
                  " is impossible for equal hard spheres (densest packing 0.7405); compress soft spheres further with `jampack compress`");
    if (a.phi >= 1.0) throw Error("--phi must be below 1");
    const double phi0 = o.target_phi > 0.0 ? std::min(a.initial_phi, o.target_phi) : a.initial_phi;
    state = MakeRandomGas(dist, static_cast<std::size_t>(a.n), phi0, a.seed);
    opts["n"] = a.n;
    opts["size_dist"] = dist.Describe();
    opts["radius_m"] = a.radius;
    opts["initial_phi"] = phi0;
    Log("random gas: " + std::to_string(a.n) + " spheres (" + dist.Describe() + "), phi " +
        std::to_string(phi0) + ", box " + std::to_string(state.packing.box.Lengths()[0]) + " m");
  }
  if (!resume) {
    opts["rate"] = a.rate;
    opts["seed"] = a.seed;
    opts["target_phi"] = o.target_phi;
    opts["jam_pressure"] = o.jam_pressure;
    opts["max_events"] = a.max_events;
    opts["max_seconds"] = a.max_seconds;
    opts["gap_tolerance"] = a.gap_tol;
  }

  // Checkpoints carry the options and the provenance, so that --resume can continue the run.
  const nlohmann::json provenance =
      resume ? ck.meta["provenance"] : (a.provenance.is_null() ? Provenance() : a.provenance);
  state.meta = nlohmann::json::object();
  state.meta["provenance"] = provenance;
  state.meta["seed"] = a.seed;
  state.meta["options"] = opts;
  state.meta["generate_args"] = ArgsJson(a);
  if (resume_frictional)  // the frictional stage's own records (RunFrictionalStage)
    for (const char* key : {"frictional_protocol", "checkpoint", "friction_list"})
      if (ck.meta.contains(key)) state.meta[key] = ck.meta[key];
  GenerateReporter log_reporter(a.checkpoint);
  TeeReporter tee(&log_reporter, a.reporter);
  Reporter* reporter = &tee;
  auto stopped = [&] { return a.stopped && a.stopped(); };
  nlohmann::json js;
  HardSphereSummary s;
  if (resume_soft || resume_frictional) {
    // The hard-sphere stage had finished: its figures are in the checkpoint.
    js = ck.meta.at("hard_sphere");
    s.termination = Termination::kConverged;
    s.phi = js.at("phi").get<double>();
  } else {
    if (resume) {
      o.resume = true;
      state.meta["hard_sphere_engine"] = ck.meta["hard_sphere_engine"];
    }
    s = RunHardSphere(o, state, reporter);
    state.meta.erase("hard_sphere_engine");
    Log(s.BriefReport());
    js = HardSphereJson(s, state, a.seed);
  }
  if (stopped()) {  // the hard-sphere state as it is, no further stage
    state.meta.erase("generate_args");
    state.meta["hard_sphere"] = WithoutTimings(js);
    nlohmann::json out = {{"n", state.packing.size()}, {"seed", a.seed}, {"hard_sphere", js},
                          {"phi", state.packing.PackingFraction()}, {"termination", TerminationName(s.termination)}};
    return {std::move(state), out};
  }
  const bool hard_failed = s.termination == Termination::kFailure;
  if (frictional) {
    if (hard_failed) throw Error("hard-sphere stage failed: " + s.message);
    return RunFrictionalStage(a, std::move(state), WithoutTimings(js), provenance, opts, reporter, resume_frictional);
  }
  const bool stress_target = a.pressure > 0.0 || a.sigma_zz > 0.0;
  // --jam (the default): the soft stage locates the jamming point from the hard-sphere packing
  // and ends just above it, unless --hard-sphere-only.
  // A hard-sphere stage stopped by a budget (--max-events, --max-seconds, --max-time; e.g.
  // equilibrium MD at --rate 0) did not jam: it ends there.
  const bool locate = a.jam && !stress_target && !a.hard_only && s.termination == Termination::kConverged;
  const bool soft = !hard_failed && (stress_target || locate ||
                                     (o.target_phi > 0.0 && s.phi < o.target_phi * (1.0 - 1e-12)));
  CompressionSummary cs;
  nlohmann::json jp;  // the jamming point (--jam)
  std::unique_ptr<DirectoryMinimizationCache> cache;
  if (soft) {
    if (!a.checkpoint.empty() && !resume_soft) {
      // The soft stage restarts from here on --resume (it is deterministic from its start).
      State snap = state;
      snap.meta["checkpoint"] = {{"stage", "soft"}};
      snap.meta["hard_sphere"] = WithoutTimings(js);
      log_reporter.OnCheckpoint(snap);
    }
    if (locate) Log("hard-sphere stage done: locating the jamming point of the soft (" + a.soft.law + ") packing");
    else if (!stress_target) Log("hard spheres jammed below the target phi: continuing as soft spheres");
    // With --checkpoint, the soft stage's finished minimisations go to CHECKPOINT.d, which a
    // resumed run replays (the same bits) instead of redoing them.
    SoftArgs soft_args = a.soft;
    if (!a.checkpoint.empty()) {
      cache = std::make_unique<DirectoryMinimizationCache>(a.checkpoint + ".d");
      if (!resume_soft) cache->Remove();  // an older run's entries
      std::error_code ec;
      fs::create_directories(a.checkpoint + ".d", ec);
      if (ec) throw Error("--checkpoint " + a.checkpoint + ".d: cannot create the directory (" + ec.message() + ")");
      soft_args.cache = cache.get();
      if (resume_soft && cache->Entries() > 0)
        Log("resuming the soft stage: " + std::to_string(cache->Entries()) + " finished minimisations in " +
            a.checkpoint + ".d");
    }
    if (locate)
      cs = RunJammingPoint(soft_args, a.phi_tol, state, reporter, opts, &jp);
    else
      cs = RunSoftTarget(soft_args, stress_target ? 0.0 : a.phi, a.pressure, a.sigma_zz, state, reporter, opts);
    opts["soft"] = a.soft.ToJson();
    Log(cs.BriefReport());
  }

  state.meta = nlohmann::json::object();
  state.meta["provenance"] = provenance;
  state.meta["seed"] = a.seed;
  state.meta["options"] = opts;
  state.meta["hard_sphere"] = WithoutTimings(js);
  // The summary: the final state's figures and verdict at the top, each stage under its key.
  nlohmann::json out;
  out["n"] = state.packing.size();
  out["seed"] = a.seed;
  out["hard_sphere"] = js;
  out["phi"] = state.packing.PackingFraction();
  out["termination"] = TerminationName(s.termination);
  if (soft) {
    nlohmann::json cj = CompressionJson(cs);
    if (!jp.is_null()) {
      cj["phi_c"] = jp["phi_c"];
      out["phi_c"] = jp["phi_c"];
      out["jamming_point"] = jp;
      state.meta["jamming_point"] = jp;
    }
    state.meta["compress"] = WithoutTimings(cj);
    out["soft"] = cj;
    out["phi"] = cs.phi;  // the final packing
    out["pressure"] = cs.pressure;
    out["termination"] = TerminationName(cs.termination);
  }
  if (stopped()) return {std::move(state), out};  // the caller stopped the run: no verdict, no files
  // The one verdict, for the state this command writes.
  const JammingVerdict verdict =
      StateVerdict(state.packing, a.soft.Law(), soft ? std::nan("") : s.reduced_pressure, soft ? a.soft.CellStrains() : 0);
  AddVerdict(out, verdict);
  // A failed run never replaces the requested output: its last state goes to OUT.failed.EXT.
  const bool soft_failed = soft && cs.termination != Termination::kConverged;
  const bool failed = hard_failed || soft_failed;
  out["failed"] = failed;
  if (failed) {
    const std::string where = WriteFailedState(state, a.output);
    if (where.find(" was written to ") != std::string::npos) out["output"] = FailedPath(a.output);
    if (a.json) std::cout << out.dump(2) << std::endl;
    if (hard_failed) throw Error("hard-sphere stage failed: " + s.message + where);
    throw Error("soft stage did not reach its target (" + std::string(TerminationName(cs.termination)) + "): " +
                cs.message + where);
  }
  Log(verdict.line);
  if (const std::string hint = soft ? ShearHint(verdict, a.soft) : ""; !hint.empty()) Log(hint);
  if (!a.output.empty()) {
    WriteState(state, a.output, FormatFromPath(a.output));
    Log("wrote " + a.output);
    out["output"] = a.output;
  }
  if (cache) cache->Remove();  // the soft stage completed
  RemoveGenerateCheckpoint(a.checkpoint);
  if (a.json) std::cout << out.dump(2) << std::endl;
  return {std::move(state), out};
}

}  // namespace jampack::app
