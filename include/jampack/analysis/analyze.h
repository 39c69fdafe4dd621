#pragma once
// The analysis of one state as one library call: force statistics (P(f), fits, participation),
// percolating force chains, g(r), S(k), bond order Q4/Q6 and the contact-number distribution,
// plus the per-grain and per-contact tables. The computation knows nothing of files: it returns
// the summary (the JSON of `jampack analyze`'s analysis.json, without the provenance the caller
// adds) and the tables (columns with units); `jampack analyze`, `jampack report` and the Python
// module's analyze() write them (apps/analyze.cpp). Units: SI.
#include "jampack/analysis/force_chains.h"
#include "jampack/analysis/force_statistics.h"
#include "jampack/analysis/structure.h"
#include "jampack/contact/law.h"
#include "jampack/core/packing.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace jampack {

struct AnalysisOptions {
  // What to compute; none set: everything (forces and chains are skipped for a state without
  // contact forces, which then gets its structure analysed and a note).
  bool forces = false, chains = false, gr = false, sk = false, order = false;
  ForceStatisticsOptions force_stats;    // 25 linear bins to 5 <f>, 20 log bins, tail fit from f = <f>
  ForceChainOptions chain_options;       // axis 2 (z) is "down", layers of 1 mean diameter
  RadialDistributionOptions gr_options;  // bin 0.002 d, r_max 3 d (d the mean diameter)
  bool gr_rmax_given = false;            // false: r_max clamped to half the shortest box length
  StructureFactorOptions sk_options;     // k_max 10 (2 pi / L), 128^3 grid, CIC window
  double bond_cutoff = 1.2;              // Q4/Q6 bonds: r < bond_cutoff (R_i + R_j)

  bool AnySelected() const { return forces || chains || gr || sk || order; }
  bool IsValid(std::string* why) const;
};

// The options as analysis.json records them under "options" (every field that shapes the
// result; "axis" as x, y or z, "sk_window" as cic or tsc).
nlohmann::json ToJson(const AnalysisOptions& options);

// One table of the analysis: written as CSV with a units header (`columns` name their units,
// e.g. "f_n [N]"); `title` is its first comment line.
struct AnalysisTable {
  std::string file;  // e.g. "contacts.csv"
  std::string title;
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
};

struct AnalysisResult {
  // analysis.json without provenance, input, input_meta and law: n, phi, box_m, contacts,
  // z_mean, rattler_fraction, pressure_pa, sigma_pa, residual_force, frictional, rattler_rule,
  // residual_torque, has_forces, options and each computed block (forces, chains, gr, sk, order,
  // coordination_distribution); no timings, so the same input gives the same bytes.
  nlohmann::json summary;
  std::vector<AnalysisTable> tables;  // in a fixed order
  double sk_fft_seconds = 0.0;        // wall time of the S(k) FFT route (0 without sk)
};

// Analyses `state` with the contact forces of `law` (the one rule of StateContactForces,
// analysis/contact_forces.h: the law's forces if the state overlaps, else its stored forces,
// else the geometric contacts of a hard-sphere state). Throws Error for invalid options or
// state, and when forces or chains are asked for explicitly of a state without forces.
AnalysisResult AnalyzeState(const State& state, const ContactLaw& law, const AnalysisOptions& options);

}  // namespace jampack
