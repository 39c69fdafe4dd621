#include "jampack/analysis/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace jampack {

SampleStatistics Summarize(const std::vector<double>& values) {
  SampleStatistics s;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double sum = 0.0;
  s.min = std::numeric_limits<double>::infinity();
  s.max = -s.min;
  for (double v : values) {
    if (!std::isfinite(v)) {
      ++s.non_finite;
      continue;
    }
    ++s.n;
    sum += v;
    s.min = std::min(s.min, v);
    s.max = std::max(s.max, v);
  }
  if (s.n == 0) {
    s.mean = s.std = s.std_error = s.min = s.max = s.median = nan;
    return s;
  }
  s.mean = sum / static_cast<double>(s.n);
  std::vector<double> sorted;
  for (double v : values)
    if (std::isfinite(v)) sorted.push_back(v);
  std::sort(sorted.begin(), sorted.end());
  const std::size_t h = sorted.size() / 2;
  s.median = sorted.size() % 2 ? sorted[h] : 0.5 * (sorted[h - 1] + sorted[h]);
  if (s.n < 2) {
    s.std = s.std_error = nan;
    return s;
  }
  double ss = 0.0;
  for (double v : values)
    if (std::isfinite(v)) ss += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(ss / static_cast<double>(s.n - 1));
  s.std_error = s.std / std::sqrt(static_cast<double>(s.n));
  return s;
}

nlohmann::json SampleStatisticsJson(const SampleStatistics& s) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  return {{"n", s.n}, {"mean", num(s.mean)}, {"std", num(s.std)}, {"std_error", num(s.std_error)}, {"median", num(s.median)},
          {"min", num(s.min)}, {"max", num(s.max)}};
}

}  // namespace jampack
