#pragma once
// `jampack analyze` around the library's AnalyzeState (analysis/analyze.h), shared by `jampack
// analyze`, `jampack report` and the Python module's analyze() (apps/analyze.cpp): the flags,
// the contact law of the state, and the files: the tables (CSV with a units header) and
// analysis.json (the library's summary with the provenance, the input and the law) in a
// directory.
#include "soft_options.h"

#include "jampack/analysis/analyze.h"
#include "jampack/core/packing.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>

namespace jampack::app {

struct AnalyzeArgs {
  bool forces = false, chains = false, gr = false, sk = false, order = false;  // none given: all
  StateLawArgs law;
  ForceStatisticsOptions force_stats;
  ForceChainOptions chain_options;
  std::string axis = "z";        // chains: direction of "down"
  RadialDistributionOptions gr_options;  // bin 0.002 d, r_max 3 d (clamped to L/2 unless given)
  bool gr_rmax_given = false;
  StructureFactorOptions sk_options;     // k_max 10 (2 pi/L), grid 128, CIC
  std::string sk_window = "cic";
  double bond_cutoff = 1.2;      // Q4/Q6 bonds: r < cutoff (R_i + R_j)
  // Not flags (the Python module): a contact law that replaces `law` (with its description for
  // analysis.json), and the provenance to record (null: the command line's).
  std::optional<ContactLaw> law_override;
  std::string law_description;
  nlohmann::json provenance;

  void AddTo(CLI::App* c);       // the analysis options (not the input/output)
  AnalysisOptions ToOptions() const;  // the library's options; throws Error for a bad --axis or --sk-window
};

// Runs the analysis of `state` (read from `source`, for messages and provenance) and writes
// the tables and analysis.json into `dir` (created if missing). Throws Error on bad input.
nlohmann::json AnalyzeState(const State& state, const std::string& source, const AnalyzeArgs& args,
                            const std::string& dir);

}  // namespace jampack::app
