// jampack analyze: force statistics, force chains, structure and order of one state. Tables go
// to the output directory (CSV with units), the summary to analysis.json (and stdout with --json).
//
//   forces_normal_linear.csv, forces_normal_log.csv   P(f/<f>) of the normal contact forces
//   forces_tangential_*.csv, forces_total_*.csv       the same when the state carries tangential forces
//   coordination.csv                                   contact-number distribution
//   chains.csv, chain_segments.csv                     percolating force chains (and their geometry)
//   particles.csv                                      per grain: radius, coordination, rattler, chain, q4, q6
//   contacts.csv                                       per contact: i, j, branch vector, overlap, f_n, f_t
#include "analyze.h"
#include "commands.h"
#include "common.h"

#include "jampack/core/error.h"
#include "jampack/io/formats.h"

#include <filesystem>
#include <iostream>

namespace jampack::app {
namespace fs = std::filesystem;


namespace {

struct AnalyzeCommandArgs {
  std::string input, output;
  bool json = false;
  AnalyzeArgs analysis;
};

void RunAnalyze(const AnalyzeCommandArgs& a) {
  std::string dir = a.output;
  if (dir.empty()) dir = (fs::path(a.input).parent_path() / (fs::path(a.input).stem().string() + "-analysis")).string();
  CheckOutputDirectory("-o", dir);  // before the (long) analysis
  const State state = ReadAnyState(a.input);
  const nlohmann::json j = AnalyzeState(state, a.input, a.analysis, dir);
  std::string line = "analyze: " + a.input + ": N = " + std::to_string(j["n"].get<std::size_t>()) + ", " +
                     std::to_string(j["contacts"].get<std::size_t>()) + " contacts";
  if (j.contains("forces")) {
    char buf[160];
    std::snprintf(buf, sizeof buf, ", Pi = %.4f, <f^2>/<f>^2 = %.4f, P(f) closer to %s",
                  j["forces"]["normal"]["participation"].get<double>(), j["forces"]["normal"]["f2_over_f_squared"].get<double>(),
                  j["forces"]["normal"]["better_fit"].get<std::string>().c_str());
    line += buf;
  }
  if (j.contains("chains")) line += ", " + std::to_string(j["chains"]["count"].get<std::size_t>()) + " spanning chains";
  Log(line);
  Log("analyze: tables and analysis.json in " + dir);
  if (a.json) std::cout << j.dump(2) << std::endl;
}

}  // namespace

void AddAnalyzeCommand(CLI::App& app) {
  auto a = std::make_shared<AnalyzeCommandArgs>();
  CLI::App* c = app.add_subcommand(
      "analyze", "Analysis of a state: force statistics and participation number, force chains, g(r), S(k), Q4/Q6 "
                 "(no selection: all)");
  c->add_option("input", a->input, "State (.jpk, .xyz, .data) with overlapping contacts")->required();
  c->add_option("-o,--output", a->output, "Output directory (default: <input stem>-analysis next to the input)");
  c->add_flag("--json", a->json, "Print the summary as JSON on stdout");
  a->analysis.AddTo(c);
  c->callback([a] { RunAnalyze(*a); });
}

}  // namespace jampack::app
