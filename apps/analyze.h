#pragma once
// The analysis of one state, shared by `jampack analyze`, `jampack report` and the Python
// module's analyze() (apps/analyze.cpp): computes what
// the options ask for, writes the tables (CSV with a units header) into a directory and returns
// the JSON summary (also written there as analysis.json).
#include "soft_options.h"

#include "jampack/analysis/force_chains.h"
#include "jampack/analysis/force_statistics.h"
#include "jampack/analysis/structure.h"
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
  void SelectAllIfNoneGiven();
  nlohmann::json ToJson() const;
};

// Runs the analysis of `state` (read from `source`, for messages and provenance) and writes
// the tables and analysis.json into `dir` (created if missing). Throws Error on bad input.
nlohmann::json AnalyzeState(const State& state, const std::string& source, AnalyzeArgs args,
                            const std::string& dir);

}  // namespace jampack::app
