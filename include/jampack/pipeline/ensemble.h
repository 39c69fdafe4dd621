#pragma once
// Ensembles of packings, one per seed (`jampack sweep --seeds A..B`, the Python module's
// sweep(seeds=...)): the seeds run on threads, each seed's result the same for any thread count
// (a seed's run shares nothing with the others), with resume: the caller says which seeds'
// earlier results can be kept (the command checks their files) and computes the others. The
// statistics of a sweep ensemble over the seeds (phi_c, beta, theta with their standard errors)
// and their JSON form. Knows nothing of files.
#include "jampack/analysis/statistics.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace jampack {

struct SeedResult {
  std::uint64_t seed = 0;
  nlohmann::json result;  // the seed's summary (e.g. PackingSweepJson), null when it failed
  bool reused = false;    // kept from an earlier run
  std::string error;      // why the seed failed ("" if it did not)
};

// For each seed (in order): reuse(seed, &result) true keeps an earlier result; else
// run(seed) computes it, and an exception becomes SeedResult::error without stopping the other
// seeds. threads: 0 = one per core (ThreadsFor, core/parallel.h). `reuse` may be empty.
std::vector<SeedResult> RunSeeds(const std::vector<std::uint64_t>& seeds, int threads,
                                 const std::function<bool(std::uint64_t seed, nlohmann::json* result)>& reuse,
                                 const std::function<nlohmann::json(std::uint64_t seed)>& run);

// One seed of a sweep ensemble: the exponents and jamming point of its PackingSweepJson.
struct SweepEnsembleRow {
  std::uint64_t seed = 0;
  std::string error;  // the seed failed: the numbers are NaN
  double phi_c = 0.0, beta = 0.0, beta_error = 0.0, theta = 0.0, theta_error = 0.0;
  double phi_c_free = 0.0, beta_free = 0.0;  // the free fit's phi_c and exponent (NaN if it failed)
};

struct SweepEnsembleSummary {
  std::vector<SweepEnsembleRow> rows;  // one per seed, in order
  std::size_t failed = 0;
  // Over the seeds that did not fail (NaNs of a seed's failed fit are left out by Summarize).
  SampleStatistics phi_c, beta, theta, phi_c_free, beta_free;
};

// The statistics of the per-seed PackingSweepJson results (fresh or reused).
SweepEnsembleSummary SummarizeSweepEnsemble(const std::vector<SeedResult>& seeds);

// Its JSON form (ensemble.json without provenance and options): seeds, failed, per_seed (each
// row, or {seed, error}), and phi_c, beta, theta, phi_c_free, beta_free (SampleStatisticsJson).
nlohmann::json SweepEnsembleJson(const SweepEnsembleSummary& s);

}  // namespace jampack
