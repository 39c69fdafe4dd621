#include "jampack/pipeline/ensemble.h"

#include "jampack/core/parallel.h"

#include <cmath>
#include <exception>
#include <limits>

namespace jampack {
namespace {

double Number(const nlohmann::json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>()
                                                                 : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

std::vector<SeedResult> RunSeeds(const std::vector<std::uint64_t>& seeds, int threads,
                                 const std::function<bool(std::uint64_t, nlohmann::json*)>& reuse,
                                 const std::function<nlohmann::json(std::uint64_t)>& run) {
  std::vector<SeedResult> out(seeds.size());
  ParallelFor(seeds.size(), ThreadsFor(seeds.size(), threads), [&](std::size_t k) {
    SeedResult& r = out[k];
    r.seed = seeds[k];
    try {
      if (reuse && reuse(r.seed, &r.result)) {
        r.reused = true;
        return;
      }
      r.result = run(r.seed);
    } catch (const std::exception& e) {
      r.result = nullptr;
      r.error = e.what();
    }
  });
  return out;
}

SweepEnsembleSummary SummarizeSweepEnsemble(const std::vector<SeedResult>& seeds) {
  SweepEnsembleSummary s;
  std::vector<double> phi_c, beta, theta, phi_c_free, beta_free;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const SeedResult& r : seeds) {
    SweepEnsembleRow row;
    row.seed = r.seed;
    row.error = r.error;
    if (!r.error.empty()) {
      ++s.failed;
      row.phi_c = row.beta = row.beta_error = row.theta = row.theta_error = row.phi_c_free = row.beta_free = nan;
      s.rows.push_back(row);
      continue;
    }
    const nlohmann::json& j = r.result;
    const nlohmann::json ff = j.is_object() ? j.value("fit_p_free", nlohmann::json::object()) : nlohmann::json::object();
    const bool free_ok = ff.is_object() && ff.value("ok", false);
    row.phi_c = Number(j, "phi_c");
    row.beta = Number(j, "beta");
    row.beta_error = Number(j, "beta_error");
    row.theta = Number(j, "theta");
    row.theta_error = Number(j, "theta_error");
    row.phi_c_free = free_ok ? Number(ff, "phi_c") : nan;
    row.beta_free = free_ok ? Number(ff, "exponent") : nan;
    phi_c.push_back(row.phi_c);
    beta.push_back(row.beta);
    theta.push_back(row.theta);
    phi_c_free.push_back(row.phi_c_free);
    beta_free.push_back(row.beta_free);
    s.rows.push_back(row);
  }
  s.phi_c = Summarize(phi_c);
  s.beta = Summarize(beta);
  s.theta = Summarize(theta);
  s.phi_c_free = Summarize(phi_c_free);
  s.beta_free = Summarize(beta_free);
  return s;
}

nlohmann::json SweepEnsembleJson(const SweepEnsembleSummary& s) {
  nlohmann::json j;
  nlohmann::json seeds = nlohmann::json::array(), per_seed = nlohmann::json::array();
  for (const SweepEnsembleRow& r : s.rows) {
    seeds.push_back(r.seed);
    if (!r.error.empty()) {
      per_seed.push_back({{"seed", r.seed}, {"error", r.error}});
      continue;
    }
    per_seed.push_back({{"seed", r.seed}, {"phi_c", r.phi_c}, {"beta", r.beta}, {"beta_error", r.beta_error},
                        {"theta", r.theta}, {"theta_error", r.theta_error}, {"phi_c_free", r.phi_c_free},
                        {"beta_free", r.beta_free}});
  }
  j["seeds"] = seeds;
  j["failed"] = s.failed;
  j["per_seed"] = per_seed;
  j["phi_c"] = SampleStatisticsJson(s.phi_c);
  j["beta"] = SampleStatisticsJson(s.beta);
  j["theta"] = SampleStatisticsJson(s.theta);
  j["phi_c_free"] = SampleStatisticsJson(s.phi_c_free);
  j["beta_free"] = SampleStatisticsJson(s.beta_free);
  return j;
}

}  // namespace jampack
