#pragma once
// jampack report without its command line (apps/report.cpp): the force analysis of every state
// of a sweep (or DEM protocol) directory into OUT/data/, OUT/data/index.json, then the figures
// and report.md by scripts/report.py. Shared by the command (cmd_report.cpp) and the Python
// module's report().
#include "analyze.h"

#include <nlohmann/json.hpp>

#include <string>

namespace jampack::app {

// The options of `jampack report` (AddReportCommand registers them as flags; the Python module
// sets them from keywords).
struct ReportArgs {
  std::string input, output = "report";
  std::string python;          // default: /usr/bin/python3 if present, else python3
  std::string script;          // default: DefaultScript()
  AnalyzeArgs analysis;
  bool dos = false;            // the vibrational density of states of every state (N' <= 2000)
  double density = 2500.0;     // [kg/m^3]
  nlohmann::json provenance;   // not a flag (the Python module): recorded in index.json (null: the command line's)
};

// Runs the report and returns index.json. Throws Error for a bad input directory (before any
// file is written), a missing script, or a failed figure script.
nlohmann::json RunReport(const ReportArgs& a);

}  // namespace jampack::app
