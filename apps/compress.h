#pragma once
// jampack compress without its command line (apps/compress.cpp): the soft stage to a target phi,
// pressure or sigma_zz, the jamming point (--phi-c), a simple shear, or with friction the
// frictional stage (one target, or a sigma_zz ramp into a directory); checkpoints, --resume and
// the failed-run rule. Shared by the command (cmd_compress.cpp, the flags) and the Python
// module's compress().
#include "soft_options.h"

#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"

#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

namespace jampack::app {

// The options of `jampack compress` (AddCompressCommand registers them as flags; the Python
// module sets them from keywords). sigma_zz is the first of sigma_zz_list.
struct CompressArgs {
  std::string input;
  double phi = 0.0;
  double pressure = 0.0;
  bool locate = false;
  double phi_tol = 1e-6;
  double sigma_zz = 0.0;
  std::string shear;       // PLANE:GAMMA, e.g. xz:1e-3
  int shear_steps = 1;
  SoftArgs soft;
  std::string output;
  bool json = false;
  std::string checkpoint;  // directory of finished minimisations (with --friction: of the stage's snapshot)
  bool resume = false;
  double checkpoint_every = 60.0;  // with --friction: seconds between snapshots [s]
  bool checkpoint_every_given = false;
  double friction = 0.0;      // Coulomb mu (0: the frictionless stage)
  std::vector<double> sigma_zz_list;  // --sigma-zz as given: one target, or a ramp (with --friction)
  bool force_tol_given = false;
  // Not flags (the Python module): a second reporter the stages also report to (it can stop the
  // run), a stop request checked after the stage (true: the state as it is is returned, no
  // verdict, no files), the provenance to record (null: the command line's), and the input
  // instead of reading the file `input` (then its name for messages).
  Reporter* reporter = nullptr;
  std::function<bool()> stopped;
  nlohmann::json provenance;
  const State* input_state = nullptr;
};

struct CompressResult {
  State state;             // the final state (of a ramp: the last target's)
  nlohmann::json summary;  // what --json prints
};

// Runs compress as the options say (every option checked before the input is read): writes
// a.output when given and prints the summary with a.json. A target not reached writes the last
// state to OUT.failed.EXT (when an output is given) and throws Error.
CompressResult RunCompress(const CompressArgs& a);

}  // namespace jampack::app
