#pragma once
// jampack dem --protocol paper without its command line (apps/dem_protocol.cpp): the seed
// paper's DEM protocol (dem/protocol.h) from a generated hard-sphere start or an input state,
// with the files of its output directory, checkpoints and --resume. Shared by `jampack dem`
// (cmd_dem.cpp) and the Python module's dem_protocol().
#include "dem_args.h"

#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace jampack::app {

// The options of `jampack dem` (AddDemCommand registers them as flags; the Python module sets
// those of the protocol from keywords).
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
  // Not flags (the Python module): the input instead of reading the file `input` (then its
  // name), a second reporter (it can stop the run), the provenance to record (null: the
  // command line's).
  const State* input_state = nullptr;
  Reporter* reporter = nullptr;
  nlohmann::json provenance;
};

// DIR/start.jpk, jammed.jpk, unjammed.jpk, target-KK.jpk, dem.csv, dem.json (returned),
// checkpoint.jpk while it runs, dump/ with --dump-every. Throws Error for bad options (before
// any work) and when the protocol does not finish.
nlohmann::json RunPaperProtocol(const DemCmdArgs& a);

}  // namespace jampack::app
