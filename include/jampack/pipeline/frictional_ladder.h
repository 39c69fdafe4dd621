#pragma once
// One packing's frictional pressure ladder as one library call (the per-packing pipeline of
// `jampack sweep --friction MU --pressures ...`): the frictional quasi-static stage
// (soft/frictional.h) takes the state to each target pressure in turn, each rung from the
// previous equilibrium, and optionally the frictional stiffness matrix's moduli and lowest
// modes at every rung (stiffness/frictional_stiffness.h). It writes no file: an observer sees
// each rung's state as it is reached (the command writes step-KK.jpk and its tables, and
// resumes from a kept rung by passing that rung's state and index). Units: SI.
#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"
#include "jampack/soft/frictional.h"
#include "jampack/stiffness/jamming_verdict.h"
#include "jampack/stiffness/modes.h"
#include "jampack/stiffness/moduli.h"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace jampack {

struct FrictionalLadderOptions {
  FrictionalOptions stage;               // material (G, nu, mu = material.friction), tolerances, minimiser
  std::vector<double> target_pressures;  // [Pa], > 0 and increasing
  double pressure_tolerance = 1e-6;      // relative, per rung
  double max_step = 1e-3;                // largest strain increment per step of a rung
  bool moduli = false;                   // the moduli and lowest modes of every rung
  int modes = 6;                         // lowest eigenvalues of the symmetric part per rung (with moduli)
  bool IsValid(std::string* why) const;
};

struct FrictionalRung {
  std::size_t step = 0;
  double target_pressure = 0.0;  // [Pa]
  FrictionalSummary stage;       // the frictional stage's summary and equilibrium report
  bool has_moduli = false;       // moduli on and the rung reached
  ModuliSummary moduli;
  LowestModesSummary modes;
  JammingVerdict verdict;        // of the rung's state (a rung reached)
  bool Reached() const { return stage.termination == Termination::kConverged; }
};

// The rung's JSON (sweep.json "steps"): FrictionalSummaryJson with step, target_pressure_pa,
// the verdict and, with moduli, K, G, G_over_K, rigid, stable, z_iso_generalised and the lowest
// eigenvalues. No verdict for a rung not reached.
nlohmann::json FrictionalRungJson(const FrictionalRung& r);
// Its rows of the tables (sweep.csv, moduli.csv), in the columns below.
std::vector<double> FrictionalRungRow(const FrictionalRung& r);
std::vector<double> FrictionalModuliRow(const FrictionalRung& r);
extern const std::vector<std::string> kFrictionalRungColumns;   // with units, e.g. "pressure [Pa]"
extern const std::vector<std::string> kFrictionalModuliColumns;

// Runs the rungs first..target_pressures.size()-1 from `state` (the previous rung's state when
// resuming; with stage.resume, the frictional stage's snapshot inside rung `first`, which then
// continues from it: stage.checkpoint_seconds makes the stage hand such snapshots to the
// reporter), calling on_rung after each with its state. Stops at the first rung not reached
// (the last entry of the result, Reached() false). Throws Error for invalid options.
std::vector<FrictionalRung> RunFrictionalLadder(const FrictionalLadderOptions& options, State& state,
                                                std::size_t first = 0,
                                                const std::function<void(const FrictionalRung&, const State&)>& on_rung = {},
                                                Reporter* reporter = nullptr);

}  // namespace jampack
