// jampack dem: run the Cundall–Strack DEM engine (dem/dem.h) on a state; optionally a LAMMPS-style
// text dump of positions, velocities, forces, angular velocities and torques every K steps (the
// same columns the deck of `convert --to lammps` dumps, for a line-by-line comparison).
#include "commands.h"
#include "common.h"
#include "dem_args.h"
#include "dem_protocol.h"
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


namespace fs = std::filesystem;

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

void RunDemCommand(const DemCmdArgs& a) {
  if (!a.protocol.empty()) {
    const nlohmann::json js = RunPaperProtocol(a);
    if (a.json) std::cout << js.dump(2) << std::endl;
    return;
  }
  if (a.input.empty()) throw Error("dem: give an input state (or --protocol paper)");
  // Options first: bad values fail before the input is read.
  DemOptions o = a.dem.Options();
  const Material mat = a.dem.OwnMaterial();
  if (a.dump_every < 0) throw Error("--dump-every must be >= 0");
  if (a.dump_every > 0 && a.dump.empty()) throw Error("--dump-every needs --dump FILE");
  if (a.resume && a.checkpoint.empty())
    throw Error("--resume needs --checkpoint FILE (the snapshot of the interrupted run), or --protocol paper");
  if (!a.checkpoint.empty()) {
    CheckCheckpointFile(a.checkpoint, a.output);
    if (!(a.checkpoint_every > 0.0)) throw Error("--checkpoint-every must be > 0 s with --checkpoint");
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
