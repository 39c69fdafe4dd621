// Ensemble statistics oracles: mean, sample std (n - 1), standard error std / sqrt(n) and median
// of hand-computable samples; non-finite values are left out and counted; n = 0 and n = 1.
#include "jampack/analysis/statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace jampack {
namespace {

TEST(Statistics, KnownSample) {
  // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sum of squares 32, sample variance 32/7.
  const SampleStatistics s = Summarize({2, 4, 4, 4, 5, 5, 7, 9});
  EXPECT_EQ(s.n, 8u);
  EXPECT_DOUBLE_EQ(s.mean, 5.0);
  EXPECT_NEAR(s.std, std::sqrt(32.0 / 7.0), 1e-15);
  EXPECT_NEAR(s.std_error, std::sqrt(32.0 / 7.0) / std::sqrt(8.0), 1e-15);
  EXPECT_DOUBLE_EQ(s.median, 4.5);
  EXPECT_DOUBLE_EQ(s.min, 2.0);
  EXPECT_DOUBLE_EQ(s.max, 9.0);
}

TEST(Statistics, MedianResistsAnOutlierAndNonFiniteValuesAreSkipped) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const SampleStatistics s = Summarize({1.48, 1.49, nan, 0.28, 1.45, INFINITY});
  EXPECT_EQ(s.n, 4u);
  EXPECT_EQ(s.non_finite, 2u);
  EXPECT_DOUBLE_EQ(s.median, 0.5 * (1.45 + 1.48));
  EXPECT_NEAR(s.mean, (1.48 + 1.49 + 0.28 + 1.45) / 4.0, 1e-15);
  EXPECT_DOUBLE_EQ(Summarize({3.0, 1.0, 2.0}).median, 2.0);
}

TEST(Statistics, TooFewValues) {
  const SampleStatistics one = Summarize({7.0});
  EXPECT_EQ(one.n, 1u);
  EXPECT_DOUBLE_EQ(one.mean, 7.0);
  EXPECT_DOUBLE_EQ(one.median, 7.0);
  EXPECT_TRUE(std::isnan(one.std));
  EXPECT_TRUE(std::isnan(one.std_error));
  const SampleStatistics none = Summarize({});
  EXPECT_EQ(none.n, 0u);
  EXPECT_TRUE(std::isnan(none.mean));
}

}  // namespace
}  // namespace jampack
