#pragma once
// jampack sweep without its command line (apps/sweep.cpp): the jamming point and a compression
// ladder above it for one packing or an ensemble of seeds, frictional ladders, --resume, the
// files of the output directory (apps/sweep_dirs.h) and the summary. Shared by the command
// (cmd_sweep.cpp) and the Python module's sweep().
#include "soft_options.h"

#include "jampack/core/reporter.h"
#include "jampack/core/packing.h"

#include <nlohmann/json.hpp>

#include <string>

namespace jampack::app {

// The options of `jampack sweep` (AddSweepCommand registers them as flags; the Python module
// sets them from keywords). The defaults are the command line's, except soft.max_step, which
// the command sets to 0.05 (one affine step per rung).
struct SweepArgs {
  std::string input;
  long long n = 1000;
  std::string seeds = "1";
  int threads = 0;
  double rate = 1e-2;
  std::string size_dist = "mono";
  double radius = 1e-4;
  double initial_phi = 0.2;
  SoftArgs soft;
  std::string dphi = "1e-5:1e-1:20";
  std::string pressures;
  bool no_locate = false;
  bool no_fire_retry = false;
  double phi_tol = 1e-6;
  int bootstrap = 200;
  std::string output;
  bool no_states = false;
  bool moduli = false;
  bool resume = false;
  bool overwrite = false;
  bool json = false;
  double friction = 0.0;        // --friction MU (with friction_given): the frictional ladder
  bool friction_given = false;
  bool force_tol_given = false;
  double friction_start_phi = 0.55;  // generated frictional sweeps: hard spheres grow to this phi
  double checkpoint_every = 60.0;    // --friction: seconds between snapshots of the current rung [s]
  // Not flags (the Python module): a second reporter the stages also report to (it can stop
  // the run), and the provenance to record (null: the command line's).
  Reporter* reporter = nullptr;
  nlohmann::json provenance;
  const State* input_state = nullptr;  // the input instead of reading the file `input` (then its name)
};

// Runs the sweep the options describe into a.output and returns its summary (one packing's
// sweep.json without rows, the frictional sweep.json, or ensemble.json: what --json prints).
// Throws Error for bad options (before any work) and for a failed packing.
nlohmann::json RunSweep(const SweepArgs& a);

}  // namespace jampack::app
