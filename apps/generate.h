#pragma once
// jampack generate without its command line (apps/generate.cpp): the hard-sphere stage from a
// random gas (or an input), then the jamming point, a soft target or the frictional stage (one
// coefficient or a list), with checkpoints, --resume and the failed-run rule. Shared by the
// command (cmd_generate.cpp, the flags) and the Python module's generate().
#include "soft_options.h"

#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace jampack::app {

// The options of `jampack generate` (AddGenerateCommand registers them as flags; the Python
// module sets them from keywords).
struct GenerateArgs {
  long long n = 0;
  double phi = 0.0;
  bool jam = false;
  bool hard_only = false;  // --hard-sphere-only: end after the hard-sphere stage
  double phi_tol = 1e-6;   // --phi-tol: bracket width of the jamming point (--jam)
  double rate = 1e-2;
  std::uint64_t seed = 1;
  std::string size_dist = "mono";
  double radius = 1e-4;
  std::string radii_file;
  std::string from;
  double initial_phi = 0.2;
  double jam_pressure = 0.0;  // 0: automatic (1e12 with --hard-sphere-only, else 1e6); ValidateGenerate sets it
  long long max_events = 0;
  double max_seconds = 0.0;
  double max_time = 0.0;
  double gap_tol = 0.0;       // 0: automatic (1e-4 at the automatic 1e6, else 1e-9); ValidateGenerate sets it
  double slowdown_pressure = 0.0;
  double slowdown_exponent = 0.5;
  double slowdown_floor = 0.01;
  double slowdown_end = 0.0;
  std::string output;
  bool json = false;
  std::string checkpoint;
  double checkpoint_every = 300.0;
  double pressure = 0.0;  // soft stage target [Pa] (0 = none)
  double sigma_zz = 0.0;  // soft stage uniaxial target [Pa] (0 = none)
  SoftArgs soft;
  std::string resume;
  std::vector<double> friction;     // --friction MU[,MU...] (empty: frictionless; one 0: frictionless)
  double friction_start_phi = 0.55; // hard spheres grow to this phi, then the frictional stage
  bool force_tol_given = false;
  bool n_given = false;                   // --n was given (refused with --from and --resume)
  bool friction_given = false;            // --friction was given (a list, one value, or 0)
  bool friction_start_phi_given = false;
  // Not flags (the Python module): a second reporter the stages also report to (it can stop the
  // run), a stop request checked between the stages (true: the state as it is is returned with
  // "termination" of the stage that stopped, no later stage), the provenance to record (null:
  // the command line's), and the input instead of reading the file `from` (then its name).
  Reporter* reporter = nullptr;
  std::function<bool()> stopped;
  nlohmann::json provenance;
  const State* from_state = nullptr;
  // The frictional stage runs when --friction is given with some mu > 0 or with several values.
  bool Frictional() const {
    return friction.size() > 1 || (friction.size() == 1 && friction.front() > 0.0);
  }
};

// The checks of every option that need no input, in the command's order (ranges in
// core/limits.h); Error with the command line's message. Sets jam when phi is 0 (the default).
void ValidateGenerate(GenerateArgs& a);

struct GenerateResult {
  State state;           // the final state (the last coefficient's for a friction list)
  nlohmann::json summary;  // what --json prints
};

// Runs generate as the options say: writes a.output (a file, or a directory for a friction
// list) when given and prints the summary on stdout with a.json. A failed stage writes its last
// state to OUT.failed.EXT (when an output is given) and throws Error.
GenerateResult RunGenerate(GenerateArgs a);

}  // namespace jampack::app
