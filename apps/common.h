#pragma once
// Helpers shared by the subcommands: logging to stderr, the JSON summary on stdout, provenance.
#include "jampack/core/reporter.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace jampack::app {

// Human log line on stderr, prefixed with the elapsed wall time (thread-safe: whole lines).
void Log(const std::string& line);
// Global flags every subcommand honours.
struct GlobalFlags {
  bool quiet = false;  // --quiet: no log lines (errors are still printed)
};
GlobalFlags& Flags();

// The command line as typed (for provenance headers).
const std::string& CommandLine();
void SetCommandLine(int argc, char** argv);

// Provenance block stored in every output's header: program, version, command line, time.
nlohmann::json Provenance();

// A summary without its timing fields (wall_seconds, events_per_second), for file headers: the
// same seed and build must give byte-identical files.
nlohmann::json WithoutTimings(nlohmann::json summary);

// A CSV table, written atomically: each comment line prefixed "# ", then the column names (units
// in brackets, e.g. "r [m]"), then the rows at full double precision (17 significant digits).
// Error if a row's length differs from the number of columns.
void WriteCsvTable(const std::string& path, const std::vector<std::string>& comments,
                   const std::vector<std::string>& columns, const std::vector<std::vector<double>>& rows);

// Prints progress lines at most every `interval_s` seconds.
class LogReporter : public Reporter {
 public:
  explicit LogReporter(double interval_s = 2.0, std::string prefix = std::string())
      : interval_s_(interval_s), prefix_(std::move(prefix)) {}
  bool OnProgress(const Progress& p) override;

 private:
  double interval_s_;
  std::string prefix_;  // e.g. "seed 3: " when several runs log at once
  double last_ = -1e30;
};

}  // namespace jampack::app
