#pragma once
// The library never prints. Long-running stages report progress through a Reporter, which can
// also stop the run (return false). apps/ turns these calls into log lines and progress bars.
#include <string>

namespace jampack {

struct State;

struct Progress {
  std::string stage;       // e.g. "hard-sphere"
  double fraction = -1.0;  // 0..1 when known, else < 0
  std::string line;        // a short human-readable status line
  // A result rather than a status: one trial of the jamming-point search, one step of a stepped
  // protocol. A log that thins out status lines (apps/: one per 2 s) shows every milestone.
  bool milestone = false;
};

class Reporter {
 public:
  virtual ~Reporter() = default;
  // Called periodically; return false to ask the stage to stop (it ends with kUserStopped).
  virtual bool OnProgress(const Progress& /*p*/) { return true; }
  // Called by long stages every `checkpoint_seconds` (a stage option) with a complete snapshot
  // that the stage can be restarted from; the caller decides where (and whether) to save it.
  virtual void OnCheckpoint(const State& /*snapshot*/) {}
};

}  // namespace jampack
