#pragma once
// How a stage ended: one enum for every stage (hard spheres, minimisers, protocols, the
// frictional stage, the DEM), each budget named for what it counts, so a summary's
// termination says what ran out. TerminationName gives the word every JSON output and log line
// uses ("converged", "iteration-budget", ...).
//
// The numeric values are stored in checkpoints (soft/minimization_cache): new values go at the
// end.

namespace jampack {

enum class Termination {
  kConverged,            // reached the stage's own criterion (a target, force balance, jamming)
  kEventBudget,          // hard spheres: max_events collision and transfer events
  kTimeBudget,           // hard spheres: max_time (reduced units)
  kWallBudget,           // max_wall_seconds of wall-clock time
  kUserStopped,          // the Reporter asked to stop
  kFailure,              // a numerical failure, or a protocol that cannot go on (message says why)
  kIterationBudget,      // a minimiser's max_iterations (L-BFGS evaluations, FIRE steps; also per frictional increment)
  kMinimizationBudget,   // a protocol's or the jamming-point bisection's max_minimizations
  kStepBudget,           // the DEM: max_steps time steps
};
const char* TerminationName(Termination t);

}  // namespace jampack
