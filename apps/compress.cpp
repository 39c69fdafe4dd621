// jampack compress (apps/compress.h) without its flags: quasi-static compression of an existing state (frictionless soft spheres):
// isotropic to a target packing fraction or pressure, or uniaxial (z only) to a target sigma_zz,
// or a simple shear of the cell at fixed volume (--shear PLANE:GAMMA). With --friction MU > 0
// the frictional stage (soft/frictional.h: Mindlin springs with history, rotations, Coulomb
// sliding) takes the --phi, --pressure and --sigma-zz targets.
#include "compress.h"
#include "common.h"
#include "jampack/core/error.h"
#include "jampack/stiffness/jamming_verdict.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"
#include "jampack/soft/frictional.h"
#include "jampack/soft/jamming_point.h"
#include "soft_options.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

namespace jampack::app {
namespace {


// A failed run never replaces the requested output: its last state goes to OUT.failed.EXT, the
// summary (with "failed") to stdout under --json, and the run ends with an Error.
void FailUnlessConverged(const State& state, Termination termination, const std::string& message,
                         const CompressArgs& a, nlohmann::json& js) {
  const bool failed = termination != Termination::kConverged;
  js["failed"] = failed;
  if (!failed) return;
  const std::string where = WriteFailedState(state, a.output);
  if (where.find(" was written to ") != std::string::npos) js["output"] = FailedPath(a.output);
  if (a.json) std::cout << js.dump(2) << std::endl;
  throw Error("target not reached (" + std::string(TerminationName(termination)) + "): " + message + where);
}

// --friction --checkpoint DIR: the frictional stage's snapshot file in DIR, checked as the
// frictionless checkpoints are (a snapshot of an earlier run needs --resume; --resume needs one).
std::string PrepareFrictionalCheckpoint(const std::string& dir, bool resume, const std::string& output) {
  namespace fs = std::filesystem;
  if (!CheckCheckpointDirectory(dir, resume, output)) return "";
  std::error_code ec;
  const std::string file = (fs::path(dir) / "frictional.jpk").string();
  const bool exists = fs::exists(file, ec);
  if (resume && !exists) throw Error("--resume: " + dir + ": no frictional checkpoint to resume from (" + file + ")");
  if (!resume && exists)
    throw Error("--checkpoint " + dir + ": holds the snapshot of an earlier frictional run (" + file +
                "); add --resume to continue it, or remove the directory");
  CreateCheckpointDirectory(dir);
  return file;
}

// --friction MU > 0: the frictional stage to --phi, --pressure or --sigma-zz.
CompressResult RunFrictional(const CompressArgs& a) {
  if (a.locate || !a.shear.empty())
    throw Error("--friction: the frictional stage takes --phi, --pressure or --sigma-zz (--phi-c and --shear are "
                "frictionless only)");
  FrictionalOptions fo = FrictionalFromArgs(a.soft, a.friction, a.force_tol_given);
  const bool ramp = a.sigma_zz_list.size() > 1;
  if (ramp && !a.checkpoint.empty())
    throw Error("--friction with a --sigma-zz ramp: no --checkpoint DIR (the ramp keeps its checkpoint in "
                "-o DIR/checkpoint.jpk; --resume continues from it)");
  if (!(a.checkpoint_every > 0.0) || !std::isfinite(a.checkpoint_every))
    throw Error("--checkpoint-every must be a finite number of seconds > 0");
  if (ramp) {
    if (a.output.empty()) throw Error("--sigma-zz with several targets writes a directory: give -o DIR");
    CheckOutputDirectory("-o", a.output);
  } else if (!a.output.empty()) {
    CheckOutputFile("-o", a.output);
  }
  const std::string checkpoint = ramp ? "" : PrepareFrictionalCheckpoint(a.checkpoint, a.resume, a.output);
  State state = a.input_state ? *a.input_state : ReadAnyState(a.input);
  const nlohmann::json input_meta = state.meta;
  nlohmann::json provenance = a.provenance.is_null() ? Provenance() : a.provenance;
  LogReporter log_reporter(2.0);
  TeeReporter tee(&log_reporter, a.reporter);
  Reporter* reporter = &tee;
  auto stopped = [&] { return a.stopped && a.stopped(); };
  // A history of normal forces only (a frictionless or hard-sphere state) carries no spring:
  // the springs start from zero at first touch either way, so it is dropped; a tangential
  // history (DEM, an earlier frictional run) is kept and must name touching pairs.
  const bool history = std::any_of(state.contacts.begin(), state.contacts.end(),
                                   [](const Contact& c) { return c.tangential != Vec3::Zero(); });
  if (!history) state.contacts.clear();
  try {
    FrictionalForces(fo, state);  // the state and its history checked before anything is said or done
  } catch (const Error& e) {
    throw Error(a.input + ": " + e.what());
  }
  Log(history ? "continuing the tangential history of " + std::to_string(state.contacts.size()) + " contacts"
              : "no tangential history in the input: springs start from zero");
  nlohmann::json opts = a.soft.ToJson();
  opts["input"] = a.input;
  opts["friction"] = a.friction;
  opts["friction_force_tolerance"] = fo.force_tolerance;
  // --checkpoint: a snapshot of the committed state after an increment, at most every
  // --checkpoint-every seconds; --resume continues from it (the same bits as the uninterrupted
  // run: the library checks the protocol, target and options, this the command's options).
  // (the run's options and provenance in its header: what --resume checks and keeps)
  CheckpointFileWriter writer(reporter, checkpoint, [args = opts, provenance](nlohmann::json& meta) {
    meta["checkpoint_args"] = args;
    meta["checkpoint_provenance"] = provenance;
  });
  if (!checkpoint.empty()) {
    fo.checkpoint_seconds = a.checkpoint_every;
    reporter = &writer;
  }
  if (a.resume && !ramp) {  // (a ramp resumes from its own directory: RunFrictionalRamp)
    State snap = ReadAnyState(checkpoint);
    const nlohmann::json& m = snap.meta;
    if (!m.is_object() || !m.contains("checkpoint_args") || !m.contains("checkpoint_provenance"))
      throw Error(checkpoint + ": not a checkpoint of `jampack compress --friction` (no checkpoint_args in its header)");
    if (m["checkpoint_args"] != opts) {
      std::string key = "?";
      for (auto it = opts.begin(); it != opts.end(); ++it)
        if (!m["checkpoint_args"].contains(it.key()) || m["checkpoint_args"][it.key()] != it.value()) {
          key = it.key();
          break;
        }
      throw Error("--resume: " + checkpoint + " was written by a run with other options (first difference: " + key +
                  "); resume with the interrupted run's command line");
    }
    provenance = m["checkpoint_provenance"];
    snap.meta.erase("checkpoint_args");
    snap.meta.erase("checkpoint_provenance");
    state = std::move(snap);
    fo.resume = true;
    Log("resuming from " + checkpoint);
  }
  if (ramp) {
    nlohmann::json failed, js;
    try {
      js = RunFrictionalRamp(a.soft, fo, a.friction, a.sigma_zz_list, a.output, state, opts, provenance, reporter,
                             a.checkpoint_every, a.resume, &failed);
    } catch (const Error&) {
      if (a.json && !failed.is_null()) std::cout << failed.dump(2) << std::endl;
      throw;
    }
    js["tangential_history"] = history;
    if (a.json) std::cout << js.dump(2) << std::endl;
    SetOutputMeta(state, input_meta, provenance, opts, js["targets"].back());
    return {std::move(state), js};
  }
  const FrictionalSummary s =
      RunFrictionalTarget(a.soft, fo, a.phi, a.pressure, a.sigma_zz, state, reporter, opts);
  Log(s.BriefReport());
  nlohmann::json js = FrictionalSummaryJson(s);
  js["friction"] = a.friction;
  js["phi"] = s.report.phi;
  js["pressure"] = s.report.pressure;
  js["sigma_zz"] = s.report.stress(2, 2);
  js["n"] = state.packing.size();
  js["tangential_history"] = history;
  if (stopped()) {  // the caller stopped the run: the state as it is, no verdict, no file
    SetOutputMeta(state, input_meta, provenance, opts, js);
    js["failed"] = false;
    return {std::move(state), js};
  }
  const JammingVerdict verdict = AssessFrictionalState(state, a.soft.Law(), a.friction);
  AddVerdict(js, verdict);
  SetOutputMeta(state, input_meta, provenance, opts, js);
  FailUnlessConverged(state, s.termination, s.message, a, js);
  Log(verdict.line);
  char line[160];
  std::snprintf(line, sizeof line, "%zu of %zu contacts sliding, max |F_t|/(mu F_n) %.6f", s.report.sliding,
                s.report.contacts, s.report.max_mobilisation);
  Log(line);
  if (!a.output.empty()) {
    WriteState(state, a.output, FormatFromPath(a.output));
    Log("wrote " + a.output + " (with the contacts' tangential history and the grains' rotations)");
    js["output"] = a.output;
  }
  if (!checkpoint.empty()) {  // the run completed: the snapshot and any temporary a killed run left
    namespace fs = std::filesystem;
    std::error_code ec;
    RemoveWithTemporaries(checkpoint);
    if (fs::is_empty(a.checkpoint, ec)) fs::remove(a.checkpoint, ec);
  }
  if (a.json) std::cout << js.dump(2) << std::endl;
  return {std::move(state), js};
}


}  // namespace

CompressResult RunCompress(const CompressArgs& a) {
  if (a.pressure < 0.0 || !std::isfinite(a.pressure)) throw Error("--pressure must be a finite pressure > 0 [Pa]");
  if (a.phi < 0.0 || !std::isfinite(a.phi)) throw Error("--phi must be a packing fraction in (0, 0.9]");
  if (a.sigma_zz < 0.0 || !std::isfinite(a.sigma_zz)) throw Error("--sigma-zz must be a finite stress > 0 [Pa]");
  if ((a.phi > 0.0) + (a.pressure > 0.0) + (a.sigma_zz > 0.0) + a.locate + !a.shear.empty() != 1)
    throw Error("give exactly one of --phi, --pressure, --sigma-zz, --phi-c and --shear");
  if (!(a.friction >= 0.0) || !std::isfinite(a.friction))
    throw Error("--friction must be a finite Coulomb coefficient >= 0 (got " + std::to_string(a.friction) + ")");
  if (a.checkpoint_every_given && (!(a.friction > 0.0) || (a.checkpoint.empty() && a.sigma_zz_list.size() < 2)))
    throw Error("--checkpoint-every goes with --friction and --checkpoint DIR, or a --friction --sigma-zz ramp (the "
                "frictionless stage keeps every finished minimisation)");
  if (a.friction > 0.0) return RunFrictional(a);
  if (a.sigma_zz_list.size() > 1)
    throw Error("--sigma-zz with several targets (a ramp) needs --friction MU > 0 (frictionless: jampack sweep, or one "
                "compress per target)");
  SimpleShearOptions so;
  if (!a.shear.empty()) {
    so = ShearFromArgs(a.shear, a.shear_steps, a.soft);
  } else if (a.shear_steps != 1) {
    throw Error("--shear-steps goes with --shear");
  }
  if (!(a.phi_tol > 0.0 && a.phi_tol <= 1e-2)) throw Error("--phi-tol must be in (0, 1e-2]");
  a.soft.Law();  // validate the options before reading the input
  a.soft.Minimizer();
  if (!a.output.empty()) CheckOutputFile("-o", a.output);
  PrepareMinimizationCheckpoint(a.checkpoint, a.resume, a.output);
  State state = a.input_state ? *a.input_state : ReadAnyState(a.input);
  const nlohmann::json input_meta = state.meta;
  LogReporter log_reporter(2.0);
  TeeReporter tee(&log_reporter, a.reporter);
  Reporter* reporter = &tee;
  nlohmann::json opts = a.soft.ToJson();
  // --checkpoint: every finished minimisation is kept; --resume replays them (same bits).
  std::unique_ptr<DirectoryMinimizationCache> cache;
  SoftArgs soft = a.soft;
  nlohmann::json provenance = a.provenance.is_null() ? Provenance() : a.provenance;
  if (!a.checkpoint.empty()) {
    cache = std::make_unique<DirectoryMinimizationCache>(a.checkpoint);
    soft.cache = cache.get();
    provenance = cache->RunProvenance(a.resume);
    if (a.resume) Log("resuming: " + std::to_string(cache->Entries()) + " finished minimisations in " + a.checkpoint);
  }
  opts["input"] = a.input;
  CompressionSummary s;
  nlohmann::json jp;
  if (a.locate) {
    s = RunJammingPoint(soft, a.phi_tol, state, reporter, opts, &jp);
  } else if (!a.shear.empty()) {
    so.minimizer = soft.Minimizer();  // (with the checkpoint cache)
    opts["shear_plane"] = so.plane;
    opts["shear_strain"] = so.strain;
    opts["shear_steps"] = so.steps;
    s = ShearSimple(so, state, reporter);
  } else
    s = RunSoftTarget(soft, a.phi, a.pressure, a.sigma_zz, state, reporter, opts);
  Log(s.BriefReport());
  nlohmann::json js = CompressionJson(s);
  if (!jp.is_null()) {
    js["phi_c"] = jp["phi_c"];
    js["jamming_point"] = jp;
  }
  js["n"] = state.packing.size();
  if (!a.shear.empty()) js["shear"] = ShearJson(s, so);
  if (a.stopped && a.stopped()) {  // the caller stopped the run: the state as it is, no verdict, no file
    SetOutputMeta(state, input_meta, provenance, opts, js);
    js["failed"] = false;
    return {std::move(state), js};
  }
  const JammingVerdict verdict = StateVerdict(state.packing, a.soft.Law(), std::nan(""), a.soft.CellStrains());
  AddVerdict(js, verdict);
  SetOutputMeta(state, input_meta, provenance, opts, js);
  FailUnlessConverged(state, s.termination, s.message, a, js);
  Log(verdict.line);
  if (const std::string hint = ShearHint(verdict, a.soft); !hint.empty()) Log(hint);
  if (!a.output.empty()) {
    WriteState(state, a.output, FormatFromPath(a.output));
    Log("wrote " + a.output);
    js["output"] = a.output;
  }
  if (cache) {
    if (a.resume) Log("reused " + std::to_string(cache->hits()) + " finished minimisations");
    cache->Remove();  // the run completed
  }
  if (a.json) std::cout << js.dump(2) << std::endl;
  return {std::move(state), js};
}

}  // namespace jampack::app
