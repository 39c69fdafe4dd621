#pragma once
// Ensemble statistics of one quantity over independent samples (e.g. packings of different
// seeds): mean, sample standard deviation (n - 1), standard error of the mean std / sqrt(n),
// and the median (robust against one outlying packing).
// Non-finite values are left out and counted. n < 2 gives std = stderr = NaN.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <vector>

namespace jampack {

struct SampleStatistics {
  std::size_t n = 0;            // finite values used
  std::size_t non_finite = 0;   // values left out
  double mean = 0.0;
  double std = 0.0;             // sample standard deviation
  double std_error = 0.0;       // std / sqrt(n)
  double median = 0.0;           // middle value (mean of the two middle ones for even n)
  double min = 0.0, max = 0.0;
};

SampleStatistics Summarize(const std::vector<double>& values);

// The JSON form: n, mean, std, std_error, median, min, max (null where not finite).
nlohmann::json SampleStatisticsJson(const SampleStatistics& s);

}  // namespace jampack
