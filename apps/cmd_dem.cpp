// jampack dem: run the Cundall–Strack DEM engine (dem/dem.h) on a state; optionally a LAMMPS-style
// text dump of positions, velocities, forces, angular velocities and torques every K steps (the
// same columns the deck of `convert --to lammps` dumps, for a line-by-line comparison).
#include "commands.h"
#include "common.h"
#include "dem_args.h"
#include "jampack/analysis/contact_forces.h"
#include "jampack/core/error.h"
#include "jampack/dem/dem.h"
#include "jampack/dem/protocol.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/core/size_distribution.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"
#include "jampack/io/state_file.h"
#include "soft_options.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <iostream>
#include <memory>
#include <sstream>

namespace jampack::app {
namespace {

struct DemCmdArgs {
  std::string input, output, dump;
  std::int64_t dump_every = 0;
  DemArgs dem;
  bool json = false;
  // --protocol paper
  std::string protocol;
  long long n = 1000;
  std::uint64_t seed = 1;
  double radius = 1e-4;          // [m]
  std::string size_dist = "mono";
  double start_phi = 0.55;       // hard-sphere start below jamming
  std::vector<double> stress;    // target sigma_zz [Pa]
  double strain_per_step = 2e-6;
  double jam_pressure = 0.0;     // [Pa]
  double stress_tolerance = 0.01;
  std::int64_t max_steps = 50000000;
  std::int64_t chunk = 200;
  std::string load = "servo";    // servo | increments (stage 3)
  double checkpoint_every = 60;  // [s] wall; --protocol: 0 = every chunk
  bool resume = false;
  std::string checkpoint;        // plain run: snapshot file (.jpk)
};

namespace fs = std::filesystem;

// jampack dem --protocol paper: hard-sphere start (or the input state), then RunDemProtocol;
// DIR/start.jpk, jammed.jpk, unjammed.jpk, target-KK.jpk, dem.csv, dem.json, checkpoint.jpk.
void RunPaperProtocol(const DemCmdArgs& a) {
  if (a.protocol != "paper") throw Error("--protocol '" + a.protocol + "': the only protocol is 'paper'");
  if (a.output.empty()) throw Error("--protocol paper needs -o DIR (an output directory)");
  DemProtocolOptions po;
  po.dem = a.dem.Options();
  po.target_sigma_zz = a.stress;
  po.strain_per_step = a.strain_per_step;
  po.jam_pressure = a.jam_pressure;
  po.stress_tolerance = a.stress_tolerance;
  po.max_steps = a.max_steps;
  po.chunk = a.chunk;
  if (a.load == "servo")
    po.load = DemProtocolOptions::Load::kServo;
  else if (a.load == "increments")
    po.load = DemProtocolOptions::Load::kIncrements;
  else
    throw Error("--load must be servo or increments (got '" + a.load + "')");
  po.servo_gain = a.dem.servo_gain;
  std::string why;
  if (!po.IsValid(&why)) throw Error(why);
  const Material mat = a.dem.OwnMaterial();
  if (!(a.checkpoint_every >= 0.0)) throw Error("--checkpoint-every must be >= 0 s");
  const fs::path dir(a.output);
  if (fs::exists(dir) && !fs::is_directory(dir)) throw Error("-o " + a.output + ": exists and is not a directory");
  CheckOutputDirectory("-o", a.output);
  const fs::path ckpt = dir / "checkpoint.jpk";
  if (a.dump_every < 0) throw Error("--dump-every must be >= 0");
  if (!a.dump.empty()) throw Error("--protocol writes its trajectory as DIR/dump/step-*.dump (--dump-every K), not --dump FILE");

  nlohmann::json opts = a.dem.ToJson();
  opts["protocol"] = "paper";
  opts["law"] = "hertz";  // the contact law later commands (analyze, moduli) read from the provenance
  opts["stress_pa"] = a.stress;
  opts["strain_per_step"] = a.strain_per_step;
  opts["jam_pressure_pa"] = a.jam_pressure;
  opts["stress_tolerance"] = a.stress_tolerance;
  opts["chunk"] = a.chunk;
  opts["load"] = a.load;
  opts["dump_every"] = a.dump_every;
  opts["shear_modulus_pa"] = mat.shear_modulus;
  opts["poisson"] = mat.poisson;
  opts["density_kg_m3"] = mat.density;

  State state;
  nlohmann::json rows = nlohmann::json::array();
  if (a.resume) {
    if (!fs::exists(ckpt)) throw Error(ckpt.string() + ": no checkpoint to resume from");
    state = ReadAnyState(ckpt.string());
    if (!state.meta.contains("dem_protocol") || !state.meta.contains("protocol_rows"))
      throw Error(ckpt.string() + ": not a checkpoint of jampack dem --protocol paper");
    rows = state.meta["protocol_rows"];
    // A run killed while writing a file leaves its temporary (the target itself is intact):
    // remove those of this directory's outputs.
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && name.find(".tmp.") != std::string::npos) fs::remove(e.path());
    }
    Log("dem: resuming from " + ckpt.string() + " at step " + std::to_string(state.meta["dem_protocol"]["steps"].get<long long>()));
  } else if (!a.input.empty()) {
    state = ReadAnyState(a.input);
    opts["input"] = a.input;
  } else {
    if (a.n < 2) throw Error("--n must be >= 2");
    CheckParticleCount("--n", a.n);
    if (!(a.start_phi > 0.0 && a.start_phi < 0.6)) throw Error("--start-phi must be in (0, 0.6)");
    const SizeDistribution dist = SizeDistribution::Parse(a.size_dist, a.radius);
    state = MakeRandomGas(dist, std::size_t(a.n), 0.3, a.seed);
    HardSphereOptions hs;
    hs.growth_rate = 0.1;
    hs.target_phi = a.start_phi;
    hs.jam_pressure = 0.0;
    hs.seed = a.seed;
    const HardSphereSummary h = RunHardSphere(hs, state);
    if (h.termination != Termination::kConverged) throw Error("dem: hard-sphere start failed: " + h.message);
    state.contacts.clear();
    state.velocity.clear();
    opts["n"] = a.n;
    opts["seed"] = a.seed;
    opts["radius_m"] = a.radius;
    opts["size_dist"] = a.size_dist;
    opts["start_phi"] = a.start_phi;
  }
  if (!a.resume) {
    state.meta = nlohmann::json::object();
    state.meta["provenance"] = Provenance();
    state.meta["options"] = opts;
    state.meta["seed"] = a.seed;
  }
  fs::create_directories(dir);
  if (!a.resume) WriteStateFile(state, (dir / "start.jpk").string());

  const std::vector<std::string> columns = {
      "stage", "target", "target_sigma_zz [Pa]", "steps [1]", "time [s]", "phi [1]", "sigma_xx [Pa]", "sigma_yy [Pa]",
      "sigma_zz [Pa]", "pressure [Pa]", "z_mean [1]", "contacts [1]", "sliding [1]", "kinetic [J]", "elastic [J]"};
  auto write_table = [&] {
    WriteFileAtomic((dir / "dem.csv").string(), [&](std::ostream& os) {
      os << "# jampack dem --protocol paper " << Provenance()["version"].get<std::string>() << "; options: " << opts.dump() << "\n";
      os << "# stage: jammed (end of the isotropic compression), unjammed (end of the expansion), target (sigma_zz reached)\n";
      for (std::size_t k = 0; k < columns.size(); ++k) os << (k ? "," : "") << columns[k];
      os << "\n";
      char buf[64];
      for (const auto& r : rows) {
        os << r["stage"].get<std::string>() << "," << r["target"].get<int>();
        for (const char* key : {"target_sigma_zz", "steps", "time", "phi", "sigma_xx", "sigma_yy", "sigma_zz", "pressure",
                                "z_mean", "contacts", "sliding", "kinetic", "elastic"}) {
          std::snprintf(buf, sizeof buf, ",%.17g", r[key].get<double>());
          os << buf;
        }
        os << "\n";
      }
    });
  };
  auto on_row = [&](const DemProtocolRow& r, const State& st) {
    nlohmann::json j = {{"stage", r.stage}, {"target", r.target}, {"target_sigma_zz", r.target_sigma_zz},
                        {"steps", double(r.steps)}, {"time", r.time}, {"phi", r.phi}, {"sigma_xx", r.stress(0, 0)},
                        {"sigma_yy", r.stress(1, 1)}, {"sigma_zz", r.stress(2, 2)}, {"pressure", r.pressure},
                        {"z_mean", r.z_mean}, {"contacts", double(r.contacts)}, {"sliding", double(r.sliding)},
                        {"kinetic", r.kinetic}, {"elastic", r.elastic}};
    rows.push_back(j);
    char name[32];
    if (r.target >= 0) std::snprintf(name, sizeof name, "target-%02d.jpk", r.target);
    else std::snprintf(name, sizeof name, "%s.jpk", r.stage.c_str());
    State out = st;
    out.meta["row"] = j;
    WriteStateFile(out, (dir / name).string());
    write_table();
    char buf[200];
    std::snprintf(buf, sizeof buf, "%s: phi %.6f, sigma_zz = %.6g Pa, p = %.6g Pa, Z = %.3f, %zu sliding -> %s",
                  r.stage.c_str(), r.phi, r.stress(2, 2), r.pressure, r.z_mean, r.sliding, name);
    Log("dem: " + std::string(buf));
  };
  // Trajectory for OVITO: one LAMMPS dump per chunk boundary that passes a multiple of
  // --dump-every (DIR/dump/step-NNNNNNNNNNNN.dump, each written atomically: a killed run leaves
  // whole files only, and the resumed run rewrites the same ones bit for bit).
  std::int64_t dumped = state.meta.contains("dem_protocol") ? state.meta["dem_protocol"]["steps"].get<std::int64_t>() : 0;
  auto dump_frame = [&](const State& st) {
    const std::int64_t steps = st.meta["dem_protocol"]["steps"].get<std::int64_t>();
    if (a.dump_every <= 0 || steps / a.dump_every == dumped / a.dump_every) return;
    dumped = steps;
    fs::create_directories(dir / "dump");
    const std::size_t n = st.packing.size();
    NamedArrays extra;
    const char* names[] = {"vx", "vy", "vz", "omegax", "omegay", "omegaz"};
    for (int c = 0; c < 6; ++c) {
      std::vector<double> col(n);
      for (std::size_t i = 0; i < n; ++i) col[i] = c < 3 ? st.velocity[i][c] : st.angular_velocity[i][c - 3];
      extra.push_back({names[c], col});
    }
    char name[48];
    std::snprintf(name, sizeof name, "step-%012lld.dump", static_cast<long long>(steps));
    WriteLammpsDump(st, (dir / "dump" / name).string(), GeometricContacts(st.packing), extra, steps);
  };
  auto last = std::chrono::steady_clock::now();
  auto on_checkpoint = [&](const State& st) {
    dump_frame(st);
    const auto now = std::chrono::steady_clock::now();
    if (a.checkpoint_every == 0.0 || std::chrono::duration<double>(now - last).count() >= a.checkpoint_every) {
      State c = st;
      c.meta["protocol_rows"] = rows;
      WriteStateFile(c, ckpt.string());
      last = now;
    }
    return true;
  };
  LogReporter reporter;
  const DemProtocolSummary s = RunDemProtocol(po, mat, state, on_row, on_checkpoint, Flags().quiet ? nullptr : &reporter);
  Log(s.BriefReport());
  write_table();
  nlohmann::json js = {{"termination", TerminationName(s.termination)}, {"message", s.message}, {"steps", s.steps},
                       {"time_step", s.time_step}, {"strain_rate", s.rate}, {"global_damping", s.global_damping},
                       {"rows", rows}, {"options", opts},
                       {"schedule", ScheduleToJson(s.schedule)},  // [steps, rate_x, rate_y, rate_z [1/s]] (convert --replay)
                       {"provenance", Provenance()}};
  const JammingVerdict verdict = DemVerdict(state, mat, a.dem.friction);
  AddVerdict(js, verdict);
  Log("dem: final state: " + verdict.line);
  WriteFileAtomic((dir / "dem.json").string(), [&](std::ostream& os) { os << js.dump(2) << "\n"; });
  if (s.termination == Termination::kConverged) {
    fs::remove(ckpt);
    RemoveStaleTemporaries(ckpt.string());
  }
  if (a.json) std::cout << js.dump(2) << std::endl;
  if (s.termination != Termination::kConverged) throw Error("dem protocol did not finish: " + s.message);
}

// One frame of a LAMMPS text dump; the columns OVITO maps by name (id, x y z, radius, ...).
void AppendFrame(std::ostringstream& out, const DemFrame& f, const std::vector<double>& radius) {
  const std::size_t n = f.position->size();
  const Vec3 L = f.box.Lengths();
  out << "ITEM: TIMESTEP\n" << f.step << "\nITEM: NUMBER OF ATOMS\n" << n << "\nITEM: BOX BOUNDS pp pp pp\n";
  char buf[512];
  for (int k = 0; k < 3; ++k) {
    std::snprintf(buf, sizeof buf, "0 %.17g\n", L[k]);
    out << buf;
  }
  out << "ITEM: ATOMS id x y z vx vy vz fx fy fz omegax omegay omegaz tqx tqy tqz radius\n";
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 &x = (*f.position)[i], &v = (*f.velocity)[i], &F = (*f.force)[i], &w = (*f.angular_velocity)[i],
               &T = (*f.torque)[i];
    std::snprintf(buf, sizeof buf,
                  "%zu %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                  i + 1, x[0], x[1], x[2], v[0], v[1], v[2], F[0], F[1], F[2], w[0], w[1], w[2], T[0], T[1], T[2],
                  radius[i]);
    out << buf;
  }
}

// Log lines, plus the plain run's checkpoints: the snapshot (with the options that shaped it and
// the length of the dump so far) and, with --dump, the dump text so far in CHECKPOINT.dump
// (written first, so that it is never shorter than the snapshot says).
class DemReporter : public LogReporter {
 public:
  DemReporter(std::string path, nlohmann::json key, nlohmann::json provenance, const std::ostringstream* dump)
      : path_(std::move(path)), key_(std::move(key)), provenance_(std::move(provenance)), dump_(dump) {}
  void OnCheckpoint(const State& snapshot) override {
    if (path_.empty()) return;
    State snap = snapshot;
    std::size_t bytes = 0;
    if (dump_) {
      const std::string text = dump_->str();
      bytes = text.size();
      WriteFileAtomic(path_ + ".dump", [&](std::ostream& out) { out << text; });
    }
    snap.meta["dem_run"] = {{"options", key_}, {"dump_bytes", bytes}, {"provenance", provenance_}};
    WriteStateFile(snap, path_);
    Log("checkpoint written to " + path_ + " (step " + std::to_string(snap.meta["dem"]["resume"]["step"].get<long long>()) + ")");
  }

 private:
  std::string path_;
  nlohmann::json key_, provenance_;
  const std::ostringstream* dump_;
};

// The first key whose value differs between two option objects (for a refused --resume).
std::string FirstDifference(const nlohmann::json& was, const nlohmann::json& now) {
  for (auto it = now.begin(); it != now.end(); ++it)
    if (!was.contains(it.key()) || was[it.key()] != it.value())
      return it.key() + " (checkpoint " + (was.contains(it.key()) ? was[it.key()].dump() : "none") + ", now " +
             it.value().dump() + ")";
  for (auto it = was.begin(); it != was.end(); ++it)
    if (!now.contains(it.key())) return it.key();
  return {};
}

void RunDemCommand(const DemCmdArgs& a) {
  if (!a.protocol.empty()) return RunPaperProtocol(a);
  if (a.input.empty()) throw Error("dem: give an input state (or --protocol paper)");
  // Options first: bad values fail before the input is read.
  DemOptions o = a.dem.Options();
  const Material mat = a.dem.OwnMaterial();
  if (a.dump_every < 0) throw Error("--dump-every must be >= 0");
  if (a.dump_every > 0 && a.dump.empty()) throw Error("--dump-every needs --dump FILE");
  if (a.resume && a.checkpoint.empty())
    throw Error("--resume needs --checkpoint FILE (the snapshot of the interrupted run), or --protocol paper");
  if (!a.checkpoint.empty()) {
    if (FormatFromPath(a.checkpoint) != FileFormat::kNative)
      throw Error("--checkpoint " + a.checkpoint + ": must be a .jpk file (the native format keeps every bit, "
                  "which a bit-exact --resume needs)");
    CheckOutputFile("--checkpoint", a.checkpoint);
    if (!(a.checkpoint_every > 0.0)) throw Error("--checkpoint-every must be > 0 s with --checkpoint");
    if (!a.output.empty() && fs::absolute(a.output) == fs::absolute(a.checkpoint))
      throw Error("--checkpoint " + a.checkpoint + ": must differ from -o");
  }
  if (!a.output.empty()) CheckOutputFile("-o", a.output);
  if (!a.dump.empty()) CheckOutputFile("--dump", a.dump, /*state_format=*/false);
  // The options recorded in the output; with the dump settings, what shapes the result (not
  // --threads, which does not change it): a resume must match.
  const nlohmann::json opts = a.dem.OutputOptions(mat);
  nlohmann::json key = opts;
  key["dump"] = !a.dump.empty();
  key["dump_every"] = a.dump_every;
  std::ostringstream dump;
  State state;
  nlohmann::json provenance = Provenance();  // a resumed run keeps the interrupted run's
  if (a.resume) {
    if (!fs::exists(a.checkpoint)) throw Error("--resume: " + a.checkpoint + ": no checkpoint to resume from");
    state = ReadAnyState(a.checkpoint);
    const nlohmann::json& m = state.meta;
    if (!m.is_object() || !m.contains("dem_run") || !m["dem_run"].is_object() || !m["dem_run"].contains("options") ||
        !m.contains("dem") || !m["dem"].is_object() || !m["dem"].contains("resume"))
      throw Error("--resume: " + a.checkpoint + ": not a checkpoint of a plain `jampack dem` run");
    const std::string diff = FirstDifference(m["dem_run"]["options"], key);
    if (!diff.empty())
      throw Error("--resume: " + a.checkpoint + " was written with other options: " + diff +
                  "; resume with the options of the interrupted run");
    if (!a.dump.empty()) {
      const std::size_t bytes = m["dem_run"].value("dump_bytes", std::size_t(0));
      const std::string dpath = a.checkpoint + ".dump";
      std::ifstream in(dpath, std::ios::binary);
      std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (!in.good() && !in.eof()) throw Error("--resume: " + dpath + ": cannot be read");
      if (text.size() < bytes)
        throw Error("--resume: " + dpath + ": " + std::to_string(text.size()) + " bytes, the checkpoint needs " +
                    std::to_string(bytes) + " (the dump so far is lost; run again without --resume)");
      dump << text.substr(0, bytes);
    }
    if (m["dem_run"].contains("provenance")) provenance = m["dem_run"]["provenance"];
    state.meta.erase("dem_run");
    o.resume = true;
    Log("resuming from " + a.checkpoint + " (step " +
        std::to_string(m["dem"]["resume"].value("step", 0LL)) + " of " + std::to_string(o.steps) + ")");
  } else {
    state = ReadAnyState(a.input);
  }
  const std::vector<double> radii = state.packing.radius;
  if (!a.dump.empty()) {
    o.output_every = a.dump_every;
    o.on_frame = [&](const DemFrame& f) {
      AppendFrame(dump, f, radii);
      return true;
    };
  }
  DemReporter reporter(a.checkpoint, key, provenance, a.dump.empty() ? nullptr : &dump);
  if (!a.checkpoint.empty()) o.checkpoint_seconds = a.checkpoint_every;
  const DemSummary s = RunDem(o, mat, state, Flags().quiet && a.checkpoint.empty() ? nullptr : &reporter);
  Log(s.BriefReport());
  nlohmann::json js = DemSummaryJson(s, state);
  state.meta["provenance"] = provenance;
  state.meta["options"] = opts;
  state.meta["dem"]["summary"] = WithoutTimings(js);
  // A failed run never replaces the requested outputs: they go to OUT.failed.EXT.
  const bool failed = s.termination == Termination::kFailure;
  js["failed"] = failed;
  const JammingVerdict verdict = DemVerdict(state, mat, a.dem.friction);
  AddVerdict(js, verdict);
  if (!failed) Log(verdict.line);
  if (!a.dump.empty()) {
    const std::string text = dump.str();
    const std::string path = failed ? FailedPath(a.dump) : a.dump;
    WriteFileAtomic(path, [&](std::ostream& out) { out << text; });
    Log("wrote " + path);
  }
  if (failed) {
    const std::string where = WriteFailedState(state, a.output);
    if (where.find(" was written to ") != std::string::npos) js["output"] = FailedPath(a.output);
    if (a.json) std::cout << js.dump(2) << std::endl;
    throw Error("dem failed: " + s.message + where);
  }
  if (!a.output.empty()) {
    WriteState(state, a.output, FormatFromPath(a.output));
    Log("wrote " + a.output);
    js["output"] = a.output;
  }
  if (!a.checkpoint.empty()) {  // the run is complete: its snapshot is no longer needed
    std::error_code ec;
    fs::remove(a.checkpoint, ec);
    fs::remove(a.checkpoint + ".dump", ec);
    RemoveStaleTemporaries(a.checkpoint);
    RemoveStaleTemporaries(a.checkpoint + ".dump");
  }
  if (a.json) std::cout << js.dump(2) << std::endl;
}

}  // namespace

void AddDemCommand(CLI::App& app) {
  auto a = std::make_shared<DemCmdArgs>();
  CLI::App* c = app.add_subcommand(
      "dem", "Cundall-Strack DEM (Hertz + incremental Mindlin friction, Tsuji damping, velocity Verlet) of a state; "
             "the model of LAMMPS pair granular hertz/material + mindlin/force (convert --to lammps writes the deck)");
  c->add_option("input", a->input, "Input state (.jpk, .xyz, .data, x y z r table); optional with --protocol paper");
  a->dem.AddTo(c, /*with_material=*/true);
  c->add_option("--dump", a->dump, "LAMMPS-style text dump: id x y z vx vy vz fx fy fz omegax omegay omegaz tqx tqy tqz");
  c->add_option("--dump-every", a->dump_every,
                "Dump every K steps (0 = only the last step); --protocol: DIR/dump/step-*.dump at the first chunk "
                "boundary past each multiple of K (id type radius x y z coordination rattler vx vy vz omegax omegay omegaz)");
  c->add_option("-o,--output", a->output, "Output state (written atomically); contacts carry the DEM history");
  c->add_flag("--json", a->json, "Print a JSON summary on stdout");
  c->add_option("--protocol", a->protocol,
                "paper: isotropic compression to jamming, expansion to just below, then sigma_zz targets (servo); -o DIR");
  c->add_option("--n", a->n, "--protocol: particles of the generated start (default 1000)");
  c->add_option("--seed", a->seed, "--protocol: seed of the generated start (default 1)");
  c->add_option("--radius", a->radius, "--protocol: radius [m] (default 1e-4)");
  c->add_option("--size-dist", a->size_dist, "--protocol: size distribution as for generate (default mono)");
  c->add_option("--start-phi", a->start_phi, "--protocol: packing fraction of the hard-sphere start (default 0.55)");
  c->add_option("--stress", a->stress, "--protocol: target sigma_zz [Pa], increasing, comma-separated")->delimiter(',');
  c->add_option("--strain-per-step", a->strain_per_step, "--protocol: box strain per time step (default 2e-6)");
  c->add_option("--jam-pressure", a->jam_pressure, "--protocol: end of the isotropic compression [Pa] (default 0.1 x first target)");
  c->add_option("--stress-tol", a->stress_tolerance, "--protocol: relative tolerance on sigma_zz (default 0.01)");
  c->add_option("--max-steps", a->max_steps, "--protocol: step budget (default 5e7)");
  c->add_option("--chunk", a->chunk, "--protocol: steps between control updates and checkpoints (default 200)");
  c->add_option("--load", a->load,
                "--protocol: how sigma_zz reaches each target: servo (stress servo, default) or increments (secant "
                "strain steps with relaxations)");
  c->add_option("--checkpoint", a->checkpoint,
                "Write a restartable snapshot (.jpk, atomic; with --dump also FILE.dump) every --checkpoint-every "
                "seconds; removed when the run completes");
  c->add_option("--checkpoint-every", a->checkpoint_every,
                "Seconds between checkpoints (default 60); --protocol: DIR/checkpoint.jpk, 0 = every chunk");
  c->add_flag("--resume", a->resume,
              "Continue an interrupted run (same command line plus --resume) from --checkpoint FILE, or with "
              "--protocol from DIR/checkpoint.jpk: the same result bit for bit");
  c->callback([a] { RunDemCommand(*a); });
}

}  // namespace jampack::app
