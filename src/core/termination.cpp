#include "jampack/core/termination.h"

namespace jampack {

const char* TerminationName(Termination t) {
  switch (t) {
    case Termination::kConverged: return "converged";
    case Termination::kEventBudget: return "event-budget";
    case Termination::kTimeBudget: return "time-budget";
    case Termination::kWallBudget: return "wall-budget";
    case Termination::kUserStopped: return "user-stopped";
    case Termination::kFailure: return "failure";
    case Termination::kIterationBudget: return "iteration-budget";
    case Termination::kMinimizationBudget: return "minimization-budget";
    case Termination::kStepBudget: return "step-budget";
  }
  return "unknown";
}

}  // namespace jampack
