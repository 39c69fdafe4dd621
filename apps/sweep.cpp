// jampack sweep (apps/sweep.h), without its command line (cmd_sweep.cpp): the jamming point and a compression ladder above it, for one packing or an
// ensemble of seeds, with the power-law fits of p(phi) and Z(phi).
//
// Per packing (directory DIR for an input state, DIR/seed-NNNN for generated ones):
//   start.jpk        the hard-sphere jammed packing (generated runs only)
//   jammed.jpk       the packing just above phi_c (LocateJammingPoint), unless --no-locate
//   step-KK.jpk      the minimised state of every ladder step (unless --no-states)
//   sweep.csv        one row per step (units header; see soft/sweep.h)
//   sweep.json       options, provenance, seed, jamming point, fits and rows (no timings)
//   moduli.csv       with --moduli: K, G (affine and relaxed), G/K and rigidity per step
//                    (stiffness/moduli.h), and in sweep.json the onset of shear rigidity: the
//                    first step from which every later step has G above round-off
// --friction MU (RunFrictionalSweep): a pressure ladder from an input state by the frictional
// stage, with --moduli the frictional stiffness matrix's moduli per rung (moduli.csv).
// Ensembles (--seeds with more than one seed) add DIR/ensemble.json and DIR/ensemble.csv with
// the per-seed phi_c, beta and theta and their means and standard errors. --resume reuses every
// seed whose sweep.json exists with the same options and whose files all read back whole; a
// seed run with other options is refused unless --overwrite.
#include "sweep.h"
#include "common.h"
#include "jampack/analysis/statistics.h"
#include "jampack/core/error.h"
#include "jampack/core/limits.h"
#include "jampack/core/parallel.h"
#include "jampack/core/size_distribution.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"
#include "jampack/io/state_file.h"
#include "jampack/pipeline/ensemble.h"
#include "jampack/pipeline/frictional_ladder.h"
#include "jampack/pipeline/packing_sweep.h"
#include "jampack/soft/jamming_point.h"
#include "jampack/soft/sweep.h"
#include "jampack/stiffness/frictional_stiffness.h"
#include "jampack/stiffness/moduli.h"
#include "soft_options.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

namespace jampack::app {
namespace {

namespace fs = std::filesystem;

// The provenance every file of the sweep records: the command line's, or the Python call's.
nlohmann::json SweepProvenance(const SweepArgs& a) { return a.provenance.is_null() ? Provenance() : a.provenance; }


// "A..B", "A,B,C" or "A" -> seeds (at most 10000).
std::vector<std::uint64_t> ParseSeeds(const std::string& spec) {
  std::vector<std::uint64_t> out;
  auto number = [&](const std::string& t) {
    std::size_t used = 0;
    unsigned long long v = 0;
    try {
      v = std::stoull(t, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (t.empty() || used != t.size() || t[0] == '-')
      throw Error("--seeds '" + spec + "': '" + t + "' is not a non-negative integer (use A..B or A,B,C)");
    return static_cast<std::uint64_t>(v);
  };
  const auto dots = spec.find("..");
  if (dots != std::string::npos) {
    const std::uint64_t a = number(spec.substr(0, dots)), b = number(spec.substr(dots + 2));
    if (b < a) throw Error("--seeds '" + spec + "': the range is empty (B < A)");
    if (b - a >= 10000) throw Error("--seeds '" + spec + "': at most 10000 seeds");
    for (std::uint64_t s = a; s <= b; ++s) out.push_back(s);
  } else {
    std::stringstream ss(spec);
    std::string t;
    while (std::getline(ss, t, ',')) out.push_back(number(t));
  }
  if (out.empty()) throw Error("--seeds '" + spec + "': no seed given");
  std::vector<std::uint64_t> sorted = out;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t k = 1; k < sorted.size(); ++k)
    if (sorted[k] == sorted[k - 1])  // two runs of one seed would write the same directory
      throw Error("--seeds '" + spec + "': seed " + std::to_string(sorted[k]) + " is given twice");
  return out;
}

// "A:B:N" -> N log-spaced values from A to B.
std::vector<double> ParseLadder(const std::string& option, const std::string& spec) {
  std::stringstream ss(spec);
  std::string t;
  std::vector<std::string> parts;
  while (std::getline(ss, t, ':')) parts.push_back(t);
  auto bad = [&](const std::string& why) {
    return Error(option + " '" + spec + "': " + why + " (use FROM:TO:STEPS, e.g. 1e-5:1e-1:20)");
  };
  if (parts.size() != 3) throw bad("expected three fields");
  double a = 0, b = 0;
  long k = 0;
  try {
    std::size_t u1 = 0, u2 = 0, u3 = 0;
    a = std::stod(parts[0], &u1);
    b = std::stod(parts[1], &u2);
    k = std::stol(parts[2], &u3);
    if (u1 != parts[0].size() || u2 != parts[1].size() || u3 != parts[2].size()) throw bad("not a number");
  } catch (const Error&) {
    throw;
  } catch (const std::exception&) {
    throw bad("not a number");
  }
  if (!std::isfinite(a) || !std::isfinite(b) || !(a > 0.0) || !(b > a)) throw bad("need 0 < FROM < TO");
  if (k < 2 || k > 1000) throw bad("STEPS must be in 2..1000");
  return LogSpaced(a, b, static_cast<int>(k));
}



std::string StepName(std::size_t k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "step-%02zu.jpk", k);
  return buf;
}

// The options of a run (provenance; and without force_threads, which does not change a result,
// the key --resume compares: ResumeKey).
nlohmann::json RunOptions(const SweepArgs& a) {
  nlohmann::json o = a.soft.ToJson();
  if (!a.input.empty()) o["input"] = a.input;
  else {
    o["n"] = a.n;
    o["rate"] = a.rate;
    o["size_dist"] = a.size_dist;
    o["radius_m"] = a.radius;
    o["initial_phi"] = a.initial_phi;
  }
  if (a.pressures.empty()) o["delta_phi"] = a.dphi;
  else o["pressures_pa"] = a.pressures;
  o["locate_phi_c"] = !a.no_locate;
  o["fire_retry"] = !a.no_fire_retry;
  o["phi_tolerance"] = a.phi_tol;
  o["bootstrap"] = a.bootstrap;
  if (a.moduli) o["moduli"] = true;
  return o;
}

nlohmann::json ResumeKey(nlohmann::json options) {
  if (options.is_object()) options.erase("force_threads");
  return options;
}

// One packing: start, jamming point, sweep, files. Returns its sweep.json content; the
// "wall_seconds" field is added after writing (files carry no timings).
nlohmann::json RunOne(const SweepArgs& a, const nlohmann::json& options, const State* input,
                      std::uint64_t seed, const fs::path& dir, bool ensemble) {
  const std::string prefix = ensemble ? "seed " + std::to_string(seed) + ": " : "";
  LogReporter log_reporter(2.0, prefix);
  TeeReporter reporter(&log_reporter, a.reporter);
  const auto t0 = std::chrono::steady_clock::now();
  fs::create_directories(dir);

  auto meta_for = [&](const char* stage) {
    nlohmann::json m;
    m["provenance"] = SweepProvenance(a);
    m["seed"] = seed;
    m["options"] = options;
    m["stage"] = stage;
    return m;
  };

  // The library's per-seed pipeline (pipeline/packing_sweep.h); this function names the files
  // and writes the log lines.
  PackingSweepOptions po;
  if (!input) {
    po.n = static_cast<std::size_t>(a.n);
    po.sizes = SizeDistribution::Parse(a.size_dist, a.radius);
    po.initial_phi = a.initial_phi;
    po.hard_sphere.growth_rate = a.rate;
  }
  po.locate_jamming_point = !a.no_locate;
  po.phi_tolerance = a.phi_tol;
  SweepOptions& so = po.sweep;
  so.law = a.soft.Law();
  so.minimizer = a.soft.Minimizer();
  so.max_step = a.soft.max_step;
  so.retry_drops_with_fire = !a.no_fire_retry;
  so.relative_tolerance = a.soft.pressure_tolerance;
  so.fit.bootstrap = a.bootstrap;
  if (a.pressures.empty()) so.delta_phi = ParseLadder("--dphi", a.dphi);
  else so.target_pressures = ParseLadder("--pressures", a.pressures);
  po.moduli = a.moduli;
  po.cell_strains = a.soft.CellStrains();

  PackingSweepObserver obs;
  obs.on_hard_sphere = [&](const State& st, const HardSphereSummary& hs) {
    Log(prefix + hs.BriefReport());
    State copy = st;
    copy.meta = meta_for("hard-sphere jammed");
    WriteState(copy, (dir / "start.jpk").string(), FileFormat::kNative);
  };
  obs.on_jamming_point = [&](const State& st, const JammingPointSummary& js, const JammingVerdict* v) {
    Log(prefix + js.BriefReport());
    if (!v) return;
    State copy = st;
    copy.meta = meta_for("just above the jamming point");
    copy.meta["jamming_point"] = JammingPointJson(js);
    WriteState(copy, (dir / "jammed.jpk").string(), FileFormat::kNative);
    Log(prefix + "jammed.jpk: " + v->line);
  };
  obs.on_step = [&](std::size_t step, const State& st, const CompressionSummary& c, const ModuliSummary* m) {
    Log(prefix + "step " + std::to_string(step) + ": " + c.BriefReport());
    if (!a.no_states) {
      State copy = st;
      copy.meta = meta_for("sweep step");
      copy.meta["step"] = step;
      copy.meta["compress"] = WithoutTimings(CompressionJson(c));
      WriteState(copy, (dir / StepName(step)).string(), FileFormat::kNative);
    }
    if (m) Log(prefix + "step " + std::to_string(step) + ": " + m->BriefReport());
  };
  PackingSweepSummary ps;
  try {
    ps = RunPackingSweep(po, seed, input, obs, &reporter);
  } catch (const Error& e) {
    throw Error(prefix + e.what());
  }
  const SweepSummary& s = ps.sweep;
  Log(prefix + s.message);
  Log(prefix + s.fit_message);
  if (s.fit_fixed_ok || !s.fit_fixed_message.empty()) Log(prefix + s.fit_fixed_message);
  Log(prefix + s.z_fit_message);
  if (ps.steps > 0) Log(prefix + "final state (step " + std::to_string(ps.steps - 1) + "): " + ps.final_verdict.line);
  if (s.fire_retries > 0)
    Log(prefix + std::to_string(s.fire_retries) +
        " step(s) left the branch with L-BFGS and were redone with FIRE, which stayed on it");
  if (s.stress_drops > 0)
    Log(prefix + std::to_string(s.stress_drops) + " stress drop(s) along the ladder; the fits use the first " +
        std::to_string(s.branch_rows) + " rows (the continuous branch)");

  nlohmann::json out = PackingSweepJson(ps);
  out["provenance"] = SweepProvenance(a);
  out["options"] = options;
  out["seed"] = seed;
  const std::vector<ModuliSummary>& moduli = ps.moduli;
  if (!moduli.empty()) {
    WriteFileAtomic((dir / "moduli.csv").string(), [&](std::ostream& os) {
      os.precision(std::numeric_limits<double>::max_digits10);
      os << "# jampack sweep moduli, seed " << seed << "; options: " << options.dump() << "\n"
         << "# units: step [-], phi [-], p [Pa], K, K_affine, G, G_affine [Pa] (isotropic averages of the "
            "stress-strain coefficients, stiffness/moduli.h), G_over_K [-], rigid [0/1], positive_definite [0/1], "
            "z_nonrattler [-]\n"
         << "step,phi,p,K,K_affine,G,G_affine,G_over_K,rigid,positive_definite,z_nonrattler\n";
      for (std::size_t k = 0; k < moduli.size(); ++k) {
        const ModuliSummary& m = moduli[k];
        os << k << "," << s.rows[k].phi << "," << s.rows[k].pressure << "," << m.bulk << "," << m.bulk_affine << ","
           << m.shear << "," << m.shear_affine << "," << m.g_over_k << "," << m.rigid << "," << m.positive_definite
           << "," << m.z_nonrattler << "\n";
      }
    });
  }

  std::ostringstream header;
  header << "jampack sweep " << Provenance()["version"].get<std::string>() << " ("
         << Provenance()["git"].get<std::string>() << "), seed " << seed << "\n"
         << "command: " << SweepProvenance(a).value("command", CommandLine()) << "\n"
         << "options: " << options.dump() << "\n";
  if (out.contains("jamming_point")) header << "phi_c = " << std::setprecision(12) << out["phi_c"].get<double>() << " (bisection)\n";
  header << "fits over rows 0.." << (s.branch_rows ? s.branch_rows - 1 : 0) << " (continuous branch; "
         << s.stress_drops << " stress drops)\n";
  header << s.fit_message << "\n" << (s.fit_fixed_message.empty() ? "" : s.fit_fixed_message + "\n")
         << s.z_fit_message;
  WriteSweepCsv(s.rows, (dir / "sweep.csv").string(), header.str());
  WriteFileAtomic((dir / "sweep.json").string(), [&](std::ostream& os) { os << out.dump(2) << "\n"; });
  out["wall_seconds"] = Since(t0);
  if (s.termination != Termination::kConverged)
    throw Error(prefix + "sweep did not finish: " + s.message);
  return out;
}

// --resume: whether the finished packing in `dir` (its sweep.json already parsed into `prev`,
// with the same options) can be reused as it is. Every file the run wrote must be there and
// whole: each state parses and records the same options, sweep.csv has one line per row, and
// moduli.csv is there when asked for. *why says what is missing or broken otherwise.
bool ReusableSeed(const SweepArgs& a, const nlohmann::json& options, const nlohmann::json& prev,
                  const fs::path& dir, std::string* why) {
  if (prev.value("termination", "") != "converged") {
    *why = "its sweep did not finish";
    return false;
  }
  if (!prev.contains("rows") || !prev["rows"].is_array()) {
    *why = "sweep.json has no rows";
    return false;
  }
  const std::size_t rows = prev["rows"].size();
  std::vector<std::string> states;
  if (a.input.empty()) states.push_back("start.jpk");
  if (!a.no_locate) states.push_back("jammed.jpk");
  if (!a.no_states)
    for (std::size_t k = 0; k < rows; ++k) states.push_back(StepName(k));
  for (const std::string& f : states) {
    try {
      const State st = ReadStateFile((dir / f).string());
      if (!st.meta.contains("options") || ResumeKey(st.meta["options"]) != ResumeKey(options)) {
        *why = f + " records other options";
        return false;
      }
    } catch (const std::exception& e) {
      *why = e.what();
      return false;
    }
  }
  std::vector<std::string> tables = {"sweep.csv"};
  if (a.moduli) tables.push_back("moduli.csv");
  for (const std::string& f : tables) {
    std::ifstream in(dir / f);
    if (!in) {
      *why = (dir / f).string() + " is missing";
      return false;
    }
    std::size_t data = 0;
    bool header = false;
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (!header) header = true;
      else ++data;
    }
    const bool complete = f == "sweep.csv" ? data == rows : data > 0;
    if (!complete) {
      *why = (dir / f).string() + " is incomplete (" + std::to_string(data) + " data lines for " +
             std::to_string(rows) + " rows)";
      return false;
    }
  }
  return true;
}

// sweep [INPUT] --friction MU --pressures FROM:TO:STEPS [--moduli]: the frictional quasi-static
// stage (soft/frictional.h) up a pressure ladder from the input state, or from a random gas
// grown as hard spheres to --friction-start-phi (DIR/start.jpk; one seed), each rung from the
// previous equilibrium; per rung DIR/step-KK.jpk (unless --no-states), a row of DIR/sweep.csv
// (stress with the tangential forces, Z, Z', sliding contacts), with --moduli the frictional
// stiffness matrix's moduli in DIR/moduli.csv (with the generalised isostatic count) and the
// onset of shear rigidity in DIR/sweep.json. The tables are rewritten atomically after every
// rung; a rung not reached stops the run (exit 1) with the rungs before it kept.
// Lowest eigenvalues of the frictional stiffness matrix's symmetric part per rung (--moduli).
constexpr int kSweepModes = 6;

// The data rows of a table written by WriteCsvTable (comments and the header skipped), as
// numbers: the run's own %.17g text, so each value reads back bit for bit. Empty if unreadable.
std::vector<std::vector<double>> ReadCsvRows(const fs::path& file) {
  std::vector<std::vector<double>> rows;
  std::ifstream in(file);
  std::string line;
  bool header = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      header = true;
      continue;
    }
    std::vector<double> row;
    std::stringstream ss(line);
    std::string field;
    try {
      while (std::getline(ss, field, ',')) row.push_back(std::stod(field));
    } catch (const std::exception&) {
      return {};
    }
    rows.push_back(row);
  }
  return rows;
}

// --friction --resume: how many rungs of `dir`'s earlier run (same options, the same ladder so
// far) can be kept: those whose sweep.json step converged, whose step state reads and records
// the same options, and whose table rows are there. Error when the directory holds a run with
// other options. Fills the kept table rows.
std::size_t ReusableRungs(const SweepArgs& a, const nlohmann::json& options, const std::vector<double>& ladder,
                          const fs::path& dir, nlohmann::json* prev, std::vector<std::vector<double>>* rows,
                          std::vector<std::vector<double>>* mrows) {
  const fs::path file = dir / "sweep.json";
  if (!fs::exists(file)) return 0;
  {
    std::ifstream in(file);
    *prev = nlohmann::json::parse(in, nullptr, false);
  }
  if (prev->is_discarded() || !prev->is_object()) {
    Log("resume: " + file.string() + " is not valid JSON: starting again");
    return 0;
  }
  if (!prev->contains("options") || ResumeKey((*prev)["options"]) != ResumeKey(options))
    throw Error("--resume: " + file.string() +
                " records a run with other options (run without --resume, or into another directory)");
  const nlohmann::json steps = prev->value("steps", nlohmann::json::array());
  *rows = ReadCsvRows(dir / "sweep.csv");
  if (a.moduli) *mrows = ReadCsvRows(dir / "moduli.csv");
  std::size_t done = 0;
  for (; done < ladder.size() && done < steps.size(); ++done) {
    const nlohmann::json& s = steps[done];
    if (!s.is_object() || s.value("termination", "") != "converged" || !s.contains("target_pressure_pa") ||
        s["target_pressure_pa"].get<double>() != ladder[done] || done >= rows->size() ||
        (a.moduli && (done >= mrows->size() || !s.contains("moduli"))))
      break;
    try {
      const State st = ReadStateFile((dir / StepName(done)).string());
      if (!st.meta.contains("options") || ResumeKey(st.meta["options"]) != ResumeKey(options)) break;
    } catch (const std::exception&) {
      break;
    }
  }
  rows->resize(std::min(rows->size(), done));
  if (a.moduli) mrows->resize(std::min(mrows->size(), done));
  return done;
}

// One packing's frictional ladder, its files in a.output (from `input`, or a gas of `seed`).
// Returns its sweep.json.
nlohmann::json RunFrictionalPacking(const SweepArgs& a, const State* input, std::uint64_t seed) {
  const double mu = a.friction;
  const FrictionalOptions fo = FrictionalFromArgs(a.soft, mu, a.force_tol_given);
  const std::vector<double> ladder = ParseLadder("--pressures", a.pressures);
  const ContactLaw law = a.soft.Law();
  nlohmann::json options = RunOptions(a);
  options["friction"] = mu;
  const fs::path dir(a.output);
  fs::create_directories(dir);
  LogReporter log_reporter(2.0, "");
  TeeReporter reporter(&log_reporter, a.reporter);
  const auto t0 = std::chrono::steady_clock::now();
  nlohmann::json out;
  out["provenance"] = SweepProvenance(a);
  out["options"] = options;
  if (!input) options["friction_start_phi"] = a.friction_start_phi;
  // --resume: keep the rungs an earlier run of the same options finished (each is continued from
  // its step state, which holds everything the stage carries: positions, rotations, springs).
  std::vector<std::vector<double>> rows, mrows;
  nlohmann::json prev;
  const std::size_t done = a.resume ? ReusableRungs(a, options, ladder, dir, &prev, &rows, &mrows) : 0;
  State state;
  if (done > 0) {
    state = ReadStateFile((dir / StepName(done - 1)).string());
    state.meta = state.meta.value("input_meta", nlohmann::json::object());
    for (const char* key : {"input", "seed", "hard_sphere"})
      if (prev.contains(key)) out[key] = prev[key];
    out["options"] = options;
    Log("resume: rungs 0.." + std::to_string(done - 1) + " kept from " + a.output + ", continuing from " +
        StepName(done - 1));
  } else if (input) {
    state = *input;
    out["input"] = a.input;
  } else {
    // A random gas grown as hard spheres to --friction-start-phi (below jamming, as generate
    // --friction): the frictional stage then takes it through jamming on the first rung.
    out["options"] = options;
    out["seed"] = seed;
    HardSphereOptions ho;
    ho.growth_rate = a.rate;
    ho.seed = seed;
    ho.target_phi = a.friction_start_phi;
    state = MakeRandomGas(SizeDistribution::Parse(a.size_dist, a.radius), static_cast<std::size_t>(a.n),
                          a.initial_phi, seed);
    const HardSphereSummary hs = RunHardSphere(ho, state, &reporter);
    Log(hs.BriefReport());
    if (hs.termination != Termination::kConverged)
      throw Error("the hard-sphere stage did not reach --friction-start-phi: " + hs.message);
    state.meta = nlohmann::json::object();
    state.meta["provenance"] = SweepProvenance(a);
    state.meta["seed"] = seed;
    state.meta["options"] = options;
    state.meta["stage"] = "hard spheres at the frictional start";
    WriteState(state, (dir / "start.jpk").string(), FileFormat::kNative);
    out["hard_sphere"] = {{"phi", hs.phi}, {"termination", TerminationName(hs.termination)}, {"events", hs.events}};
  }
  out["n"] = state.packing.size();
  out["friction"] = mu;
  out["ladder"] = "pressure";
  const nlohmann::json input_meta = state.meta;
  // The library's ladder (pipeline/frictional_ladder.h); this function keeps the rungs of
  // --resume, names the files and writes the log lines.
  FrictionalLadderOptions lo;
  lo.stage = fo;
  lo.stage.checkpoint_seconds = a.no_states ? 0.0 : a.checkpoint_every;
  // --resume inside a rung: the frictional stage's snapshot of rung `done`, if the interrupted
  // run of these options left one (DIR/rung-checkpoint.jpk, meta.rung_checkpoint).
  const fs::path rung_checkpoint = dir / "rung-checkpoint.jpk";
  if (a.resume && done < ladder.size() && fs::exists(rung_checkpoint)) {
    State snap;
    try {
      snap = ReadStateFile(rung_checkpoint.string());
    } catch (const std::exception& e) {
      Log("resume: " + rung_checkpoint.string() + " unreadable (" + e.what() + "): the rung starts again");
    }
    const nlohmann::json rc = snap.meta.value("rung_checkpoint", nlohmann::json::object());
    if (rc.value("rung", -1LL) == static_cast<long long>(done) && rc.contains("options") &&
        ResumeKey(rc["options"]) == ResumeKey(options) && snap.meta.contains("frictional_protocol")) {
      snap.meta.erase("rung_checkpoint");
      state = std::move(snap);
      lo.stage.resume = true;
      Log("resume: continuing step " + std::to_string(done) + " from " + rung_checkpoint.string());
    } else if (snap.packing.size() > 0) {
      Log("resume: " + rung_checkpoint.string() + " is of another step or run: step " + std::to_string(done) +
          " starts again");
    }
  }
  // Snapshots of the rung in progress (its index: `current`) to DIR/rung-checkpoint.jpk.
  std::size_t current = done;
  CheckpointFileWriter writer(&reporter, rung_checkpoint.string(), [&current, &options](nlohmann::json& meta) {
    meta["rung_checkpoint"] = {{"rung", current}, {"options", options}};
  });
  lo.target_pressures = ladder;
  lo.pressure_tolerance = a.soft.pressure_tolerance;
  lo.max_step = a.soft.max_step;
  lo.moduli = a.moduli;
  lo.modes = kSweepModes;
  ModuliOptions mod;
  mod.law = law;
  mod.min_contacts = 2;
  const std::vector<std::string>& columns = kFrictionalRungColumns;
  const std::vector<std::string> comments = {
      "jampack sweep --friction " + std::to_string(mu) + ": frictional quasi-static pressure ladder from " +
          (input ? a.input : std::string("start.jpk (generated)")) +
          " (each rung from the previous equilibrium); stress with the tangential forces, compressive positive; "
          "rattlers: fewer than 2 contacts",
      "options: " + options.dump()};
  const std::vector<std::string>& mcolumns = kFrictionalModuliColumns;
  const std::vector<std::string> mcomments = {
      "jampack sweep --friction " + std::to_string(mu) + " --moduli: moduli of every rung from the frictional stiffness "
      "matrix (stiffness/frictional_stiffness.h, docs/frictional.md): K, G isotropic averages of the relaxed and "
      "affine stress-strain coefficients; rigid: every homogeneous strain costs work; stable: the symmetric part of "
      "the stiffness matrix is positive definite; z_iso_generalised = 4 + 2 N_m / (3 N') with the sliding contacts "
      "as fully mobilised (Shundyak, van Hecke & van Saarloos 2007); min_eigenvalue: smallest eigenvalue of the "
      "relaxed C (Mandel form); lambda_1, negative_modes: the lowest eigenvalue of the symmetric part of the "
      "stiffness matrix beyond the translations and the numbers of negative and zero ones among its " +
          std::to_string(kSweepModes) + " lowest (LowestFrictionalModes), free spins pinned beforehand",
      "options: " + options.dump()};
  std::vector<ModuliSummary> moduli;
  std::vector<double> phis, ps;
  nlohmann::json steps = nlohmann::json::array();
  JammingVerdict verdict;
  for (std::size_t k = 0; k < done; ++k) {
    steps.push_back(prev["steps"][k]);
    if (a.moduli) {  // the onset rule needs the summaries: recomputed from the kept states
      moduli.push_back(ComputeFrictionalModuli(mod, fo, ReadStateFile((dir / StepName(k)).string())));
      phis.push_back(mrows[k][1]);
      ps.push_back(mrows[k][2]);
    }
  }
  if (done > 0) out["resumed_rungs"] = done;
  if (done == ladder.size()) verdict = AssessFrictionalState(state, law, mu, {}, a.moduli ? &moduli.back() : nullptr);
  auto write_tables = [&]() {
    WriteCsvTable((dir / "sweep.csv").string(), comments, columns, rows);
    if (a.moduli) WriteCsvTable((dir / "moduli.csv").string(), mcomments, mcolumns, mrows);
  };
  auto on_rung = [&](const FrictionalRung& rung, const State& st) {
    const std::size_t k = rung.step;
    Log("step " + std::to_string(k) + ": " + rung.stage.BriefReport());
    nlohmann::json row = FrictionalRungJson(rung);
    if (!rung.Reached()) {
      steps.push_back(row);
      out["steps"] = steps;
      out["termination"] = TerminationName(rung.stage.termination);
      write_tables();
      WriteFileAtomic((dir / "sweep.json").string(), [&](std::ostream& os) { os << out.dump(2) << "\n"; });
      throw Error("step " + std::to_string(k) + " (p = " + std::to_string(ladder[k]) + " Pa) not reached (" +
                  TerminationName(rung.stage.termination) + "): " + rung.stage.message + "; the steps before it stay in " +
                  a.output);
    }
    if (rung.has_moduli) {
      Log("step " + std::to_string(k) + ": " + rung.moduli.BriefReport());
      if (rung.modes.termination != Termination::kConverged)
        Log("WARNING step " + std::to_string(k) + " lowest modes: " + rung.modes.message);
      moduli.push_back(rung.moduli);
      phis.push_back(rung.stage.report.phi);
      ps.push_back(rung.stage.report.pressure);
      mrows.push_back(FrictionalModuliRow(rung));
    }
    verdict = rung.verdict;
    if (!a.no_states) {
      State copy = st;
      copy.meta = nlohmann::json::object();
      copy.meta["provenance"] = SweepProvenance(a);
      if (input_meta.contains("seed")) copy.meta["seed"] = input_meta["seed"];
      copy.meta["options"] = options;  // with "friction": moduli of a step finds mu there
      copy.meta["input_meta"] = input_meta;
      copy.meta["sweep"] = WithoutTimings(row);
      copy.meta["stage"] = "frictional sweep step";
      copy.meta["step"] = k;
      WriteState(copy, (dir / StepName(k)).string(), FileFormat::kNative);
    }
    rows.push_back(FrictionalRungRow(rung));
    steps.push_back(row);
    write_tables();
    // The checkpoint --resume continues from: the rungs so far (the tables and states are written).
    out["steps"] = steps;
    out["termination"] = "incomplete";
    WriteFileAtomic((dir / "sweep.json").string(), [&](std::ostream& os) { os << out.dump(2) << "\n"; });
    current = k + 1;
    RemoveWithTemporaries(rung_checkpoint);  // the finished rung's state supersedes its snapshot
  };
  if (done < ladder.size()) RunFrictionalLadder(lo, state, done, on_rung, &writer);
  out["steps"] = steps;
  out["termination"] = "converged";
  AddVerdict(out, verdict);
  if (a.moduli) out["rigidity"] = RigidityOnsetJson(moduli, phis, ps);
  WriteFileAtomic((dir / "sweep.json").string(), [&](std::ostream& os) { os << out.dump(2) << "\n"; });
  Log("final state (step " + std::to_string(ladder.size() - 1) + "): " + verdict.line);
  if (a.moduli) {
    const nlohmann::json& rj = out["rigidity"];
    Log(rj["onset_step"].is_null() ? std::string("no onset of shear rigidity along the ladder")
                                   : "onset of shear rigidity at step " + std::to_string(rj["onset_step"].get<int>()) +
                                         " (p = " + std::to_string(rj["onset_pressure"].get<double>()) + " Pa)");
  }
  Log("wrote " + a.output + " (" +
      std::to_string(Since(t0)) + " s)");
  return out;
}

// sweep --friction: one packing (files in DIR), or an ensemble of generated packings, one per
// seed in DIR/seed-NNNN (each as one packing, --resume per packing), with DIR/ensemble.csv (per
// rung: mean and standard error over the seeds of p, phi, Z', and with --moduli K, G, G/K and the
// fractions rigid and stable) and DIR/ensemble.json (each seed's onset of shear rigidity and
// their statistics). A packing that fails stops the run; the ones before it stay.
nlohmann::json RunFrictionalSweep(const SweepArgs& a, const State* input, const std::vector<std::uint64_t>& seeds) {
  if (a.pressures.empty()) throw Error("--friction: give the ladder as --pressures FROM:TO:STEPS [Pa]");
  if (a.resume && a.no_states) throw Error("--friction --resume continues from the step states: leave out --no-states");
  if (!(a.friction_start_phi > 0.0 && a.friction_start_phi <= 0.6))
    throw Error("--friction-start-phi must be in (0, 0.6] (got " + std::to_string(a.friction_start_phi) + ")");
  if (!(a.checkpoint_every > 0.0) || !std::isfinite(a.checkpoint_every))
    throw Error("--checkpoint-every must be a finite number of seconds > 0");
  if (seeds.size() == 1) {
    return RunFrictionalPacking(a, input, seeds[0]);
  }
  const fs::path root(a.output);
  fs::create_directories(root);
  std::vector<nlohmann::json> outs;
  std::vector<std::vector<std::vector<double>>> tables, mtables;  // [seed][rung][column]
  for (std::uint64_t seed : seeds) {
    char name[32];
    std::snprintf(name, sizeof name, "seed-%04llu", static_cast<unsigned long long>(seed));
    SweepArgs b = a;
    b.output = (root / name).string();
    Log("packing " + std::string(name) + " (" + std::to_string(outs.size() + 1) + " of " +
        std::to_string(seeds.size()) + ")");
    outs.push_back(RunFrictionalPacking(b, nullptr, seed));
    tables.push_back(ReadCsvRows(fs::path(b.output) / "sweep.csv"));
    if (a.moduli) mtables.push_back(ReadCsvRows(fs::path(b.output) / "moduli.csv"));
  }
  const std::vector<double> ladder = ParseLadder("--pressures", a.pressures);
  // Column (index into the packing's tables) -> ensemble columns "<name> mean", "<name> std_error".
  struct Quantity {
    const char* name;
    bool moduli;  // from moduli.csv (else sweep.csv)
    int column;
    bool fraction;  // a 0/1 flag: its mean is the fraction of the seeds
  };
  std::vector<Quantity> qs = {{"pressure [Pa]", false, 2, false}, {"phi [1]", false, 6, false},
                              {"z_nonrattler [1]", false, 8, false}, {"sliding [1]", false, 11, false}};
  if (a.moduli) {
    qs.push_back({"K [Pa]", true, 3, false});
    qs.push_back({"G [Pa]", true, 5, false});
    qs.push_back({"G_over_K [1]", true, 7, false});
    qs.push_back({"rigid", true, 8, true});
    qs.push_back({"stable", true, 9, true});
  }
  std::vector<std::string> columns = {"step [1]", "target_pressure [Pa]", "seeds [1]"};
  for (const Quantity& q : qs) {
    if (q.fraction) {
      columns.push_back(std::string(q.name) + " fraction [1]");
    } else {
      columns.push_back(std::string(q.name).insert(std::string(q.name).find(' '), " mean"));
      columns.push_back(std::string(q.name).insert(std::string(q.name).find(' '), " std_error"));
    }
  }
  std::vector<std::vector<double>> rows;
  for (std::size_t k = 0; k < ladder.size(); ++k) {
    std::vector<double> row = {double(k), ladder[k], double(seeds.size())};
    for (const Quantity& q : qs) {
      std::vector<double> v;
      for (std::size_t s = 0; s < seeds.size(); ++s) {
        const auto& t = q.moduli ? mtables[s] : tables[s];
        v.push_back(k < t.size() && q.column < int(t[k].size()) ? t[k][q.column] : std::nan(""));
      }
      const SampleStatistics st = Summarize(v);
      row.push_back(st.mean);
      if (!q.fraction) row.push_back(st.std_error);
    }
    rows.push_back(row);
  }
  nlohmann::json options = RunOptions(a);
  options["friction"] = a.friction;
  options["seeds"] = a.seeds;
  WriteCsvTable((root / "ensemble.csv").string(),
                {"jampack sweep --friction " + std::to_string(a.friction) + " over " + std::to_string(seeds.size()) +
                     " seeds: per rung, the mean and standard error of the mean over the packings (seed-NNNN/); "
                     "rigid, stable: the fraction of the packings",
                 "options: " + options.dump()},
                columns, rows);
  nlohmann::json ens;
  ens["provenance"] = SweepProvenance(a);
  ens["options"] = options;
  ens["seeds"] = seeds;
  ens["packings"] = nlohmann::json::array();
  std::vector<double> onset_p, onset_phi;
  for (std::size_t s = 0; s < seeds.size(); ++s) {
    nlohmann::json p = {{"seed", seeds[s]}, {"verdict", outs[s].value("verdict", "")}};
    if (a.moduli) {
      p["rigidity"] = outs[s]["rigidity"];
      if (!outs[s]["rigidity"]["onset_step"].is_null()) {
        onset_p.push_back(outs[s]["rigidity"]["onset_pressure"].get<double>());
        onset_phi.push_back(outs[s]["rigidity"]["onset_phi"].get<double>());
      }
    }
    ens["packings"].push_back(p);
  }
  if (a.moduli) {
    auto stats = [](const std::vector<double>& v) {
      const SampleStatistics st = Summarize(v);
      return nlohmann::json{{"n", st.n}, {"mean", st.mean}, {"std_error", st.std_error}, {"median", st.median},
                            {"min", st.min}, {"max", st.max}};
    };
    ens["onset_pressure_pa"] = stats(onset_p);
    ens["onset_phi"] = stats(onset_phi);
    ens["packings_with_onset"] = onset_p.size();
  }
  WriteFileAtomic((root / "ensemble.json").string(), [&](std::ostream& os) { os << ens.dump(2) << "\n"; });
  Log("wrote " + a.output + "/ensemble.csv, ensemble.json (" + std::to_string(seeds.size()) + " packings)");
  return ens;
}

}  // namespace

nlohmann::json RunSweep(const SweepArgs& a) {
  if (a.output.empty()) throw Error("give an output directory with -o DIR");
  CheckOutputDirectory("-o", a.output);
  a.soft.Law();
  a.soft.Minimizer();
  a.soft.CheckRelaxCell(false, false);  // (the sweep locates phi_c at fixed volume first)
  if (a.pressures.empty()) ParseLadder("--dphi", a.dphi);
  else ParseLadder("--pressures", a.pressures);
  if (!(a.phi_tol > 0.0) || !(a.phi_tol <= 1e-2)) throw Error("--phi-tol must be in (0, 1e-2]");
  if (a.bootstrap < 0) throw Error("--bootstrap must be >= 0");
  if (a.threads < 0) throw Error("--threads must be >= 0 (0 = one per core)");
  std::vector<std::uint64_t> seeds = ParseSeeds(a.seeds);
  std::unique_ptr<State> input;
  if (!a.input.empty()) {
    if (seeds.size() > 1) throw Error("--seeds runs several generated packings; it cannot be used with an input state");
    input = std::make_unique<State>(a.input_state ? *a.input_state : ReadAnyState(a.input));
  } else {
    char buf[256];
    CheckParticleCount("--n", a.n);
    if (!(a.radius >= limits::kMinRadius && a.radius <= limits::kMaxRadius)) {
      std::snprintf(buf, sizeof buf, "--radius must be in [%g, %g] m (got %g)", limits::kMinRadius, limits::kMaxRadius, a.radius);
      throw Error(buf);
    }
    if (!(a.initial_phi > 0.0 && a.initial_phi <= 0.3)) throw Error("--initial-phi must be in (0, 0.3]");
    if (!(a.rate > 0.0 && a.rate <= limits::kMaxGrowthRate)) {
      std::snprintf(buf, sizeof buf, "--rate must be in (0, %g] (got %g): faster growth is outside what the "
                    "Lubachevsky-Stillinger method is valid for", limits::kMaxGrowthRate, a.rate);
      throw Error(buf);
    }
    SizeDistribution::Parse(a.size_dist, a.radius);
  }
  if (a.friction_given) return RunFrictionalSweep(a, input.get(), seeds);
  const nlohmann::json options = RunOptions(a);
  const fs::path root(a.output);
  fs::create_directories(root);

  // --resume: a finished packing's directory with other options is refused (before any work)
  // unless --overwrite; then it is recomputed.
  auto seed_dir = [&](std::uint64_t seed) {
    char name[32];
    std::snprintf(name, sizeof name, "seed-%04llu", static_cast<unsigned long long>(seed));
    return a.input.empty() ? root / name : root;
  };
  std::vector<nlohmann::json> previous(seeds.size());
  if (a.resume)
    for (std::size_t k = 0; k < seeds.size(); ++k) {
      const fs::path f = seed_dir(seeds[k]) / "sweep.json";
      if (!fs::exists(f)) continue;
      std::ifstream in(f);
      previous[k] = nlohmann::json::parse(in, nullptr, false);
      if (previous[k].is_discarded() || !previous[k].is_object()) {
        Log(f.string() + ": unreadable, its packing is redone");
        previous[k] = nlohmann::json();
        continue;
      }
      const nlohmann::json was = ResumeKey(previous[k].value("options", nlohmann::json::object()));
      if (was != ResumeKey(options)) {
        if (!a.overwrite)
          throw Error(f.string() + " was run with other options (" + FirstDifference(was, ResumeKey(options)) +
                      "); use another -o directory, the same options, or --overwrite to recompute it");
        Log(f.string() + ": other options (" + FirstDifference(was, ResumeKey(options)) + "), recomputed (--overwrite)");
        previous[k] = nlohmann::json();
      }
    }

  const int threads = ThreadsFor(seeds.size(), a.threads);
  if (seeds.size() > 1) Log("ensemble of " + std::to_string(seeds.size()) + " packings on " + std::to_string(threads) + " threads");
  auto position = [&](std::uint64_t seed) {
    for (std::size_t k = 0; k < seeds.size(); ++k)
      if (seeds[k] == seed) return k;
    return seeds.size();
  };
  // The library's ensemble runner (pipeline/ensemble.h): reuse checks a seed's files, run is
  // one packing (RunOne).
  const std::vector<SeedResult> results = RunSeeds(
      seeds, a.threads,
      [&](std::uint64_t seed, nlohmann::json* result) {
        const std::size_t k = position(seed);
        if (previous[k].is_null()) return false;
        const fs::path dir = seed_dir(seed);
        std::string why;
        if (ReusableSeed(a, options, previous[k], dir, &why)) {
          Log("seed " + std::to_string(seed) + ": reusing " + (dir / "sweep.json").string() + " (every file checked)");
          *result = previous[k];
          return true;
        }
        Log("seed " + std::to_string(seed) + ": redoing it: " + why);
        return false;
      },
      [&](std::uint64_t seed) {
        try {
          return RunOne(a, options, input.get(), seed, seed_dir(seed), seeds.size() > 1);
        } catch (const std::exception& e) {
          Log("seed " + std::to_string(seed) + ": failed: " + e.what());
          throw;
        }
      });

  nlohmann::json summary;
  std::size_t failed = 0;
  for (const SeedResult& r : results) failed += !r.error.empty();
  if (seeds.size() == 1) {
    if (failed) throw Error(results[0].error);
    summary = results[0].result;
    summary.erase("rows");
  } else {
    const SweepEnsembleSummary es = SummarizeSweepEnsemble(results);
    std::ostringstream csv;
    csv.precision(std::numeric_limits<double>::max_digits10);
    csv << "# jampack sweep ensemble " << Provenance()["version"].get<std::string>() << "; options: " << options.dump() << "\n"
        << "# units: seed [-], phi_c [-], beta [-], beta_error [-], theta [-], theta_error [-], "
           "phi_c_free [-], beta_free [-] (p = A (phi - phi_c)^beta, Z' - Z_iso = A_z (phi - phi_c)^theta)\n"
        << "seed,phi_c,beta,beta_error,theta,theta_error,phi_c_free,beta_free\n";
    for (const SweepEnsembleRow& r : es.rows)
      if (r.error.empty())
        csv << r.seed << "," << r.phi_c << "," << r.beta << "," << r.beta_error << "," << r.theta << ","
            << r.theta_error << "," << r.phi_c_free << "," << r.beta_free << "\n";
    summary = SweepEnsembleJson(es);
    summary["provenance"] = SweepProvenance(a);
    summary["options"] = options;
    WriteFileAtomic((root / "ensemble.json").string(), [&](std::ostream& os) { os << summary.dump(2) << "\n"; });
    WriteFileAtomic((root / "ensemble.csv").string(), [&](std::ostream& os) { os << csv.str(); });
    auto line = [&](const char* name, const nlohmann::json& st) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "%s = %.6g +- %.2g (std error, %zu packings)", name,
                    st["mean"].is_number() ? st["mean"].get<double>() : std::nan(""),
                    st["std_error"].is_number() ? st["std_error"].get<double>() : std::nan(""),
                    st["n"].get<std::size_t>());
      Log(buf);
    };
    line("phi_c", summary["phi_c"]);
    line("beta", summary["beta"]);
    line("theta", summary["theta"]);
    Log("wrote " + (root / "ensemble.json").string());
  }
  if (failed) throw Error(std::to_string(failed) + " of " + std::to_string(seeds.size()) + " packings failed (see the log; the others are in " + a.output + ")");
  return summary;
}


}  // namespace jampack::app
