// Core oracles: periodic box, RNG stream and statistics, size distributions, cell list.
#include "jampack/core/box.h"
#include "jampack/core/cell_list.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"
#include "jampack/core/size_distribution.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <utility>
#include <vector>

namespace jampack {
namespace {

// True if v is (to rounding) an integer.
bool NearInteger(double v, double tol = 1e-9) { return std::abs(v - std::nearbyint(v)) < tol; }

void CheckMinimumImage(const Box& box, Rng& rng) {
  const Vec3 L = box.Lengths();
  for (int t = 0; t < 20000; ++t) {
    Vec3 d;
    for (int k = 0; k < 3; ++k) d[k] = rng.Uniform(-7.3, 7.3) * L[k];
    const Vec3 m = box.MinimumImage(d);
    for (int k = 0; k < 3; ++k) {
      ASSERT_LE(std::abs(m[k]), 0.5 * L[k] * (1 + 1e-12)) << "component " << k;
      const double shift = (d[k] - m[k]) / L[k];
      ASSERT_TRUE(NearInteger(shift)) << "d - MinimumImage(d) not a lattice vector: " << shift;
    }
    // The minimum image is also the shortest of the 27 neighbouring images.
    double best = std::numeric_limits<double>::infinity();
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int c = -1; c <= 1; ++c)
          best = std::min(best, (m + Vec3(a * L[0], b * L[1], c * L[2])).norm());
    ASSERT_LE(m.norm(), best * (1 + 1e-12));
  }
  // Already-short vectors are unchanged.
  const Vec3 small(0.2 * L[0], -0.3 * L[1], 0.49 * L[2]);
  EXPECT_EQ(box.MinimumImage(small), small);
  // Exactly one box length maps to zero.
  EXPECT_NEAR(box.MinimumImage(Vec3(L[0], 0, 0)).norm(), 0.0, 1e-15 * L[0]);
}

TEST(Box, MinimumImageCubic) {
  Rng rng(11);
  CheckMinimumImage(Box::Cubic(3.0), rng);
}

TEST(Box, MinimumImageOrthorhombic) {
  Rng rng(12);
  CheckMinimumImage(Box::Orthorhombic(1.0, 2.5, 7.25), rng);
  CheckMinimumImage(Box::Orthorhombic(1e-3, 4e-3, 2.2e-3), rng);  // SI-sized box
}

TEST(Box, WrapIntoPrimaryCell) {
  const Box box = Box::Orthorhombic(2.0, 3.0, 5.5);
  const Vec3 L = box.Lengths();
  Rng rng(13);
  std::vector<Vec3> inputs = {Vec3(-1e6, 1e6, -3.3e5), Vec3(-1e-300, -1e-17, 0.0),
                              Vec3(2.0, 3.0, 5.5), Vec3(-2.0, -3.0, -5.5),
                              Vec3(1e9 + 0.25, -1e9 - 0.75, 12345.678)};
  for (int t = 0; t < 10000; ++t)
    inputs.emplace_back(rng.Uniform(-1e4, 1e4), rng.Uniform(-1e4, 1e4), rng.Uniform(-1e4, 1e4));
  for (const Vec3& x : inputs) {
    const Vec3 w = box.Wrap(x);
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(w[k], 0.0) << x.transpose();
      ASSERT_LT(w[k], L[k]) << x.transpose();
      // Same point modulo the lattice (relative to the input's magnitude).
      const double shift = (x[k] - w[k]) / L[k];
      ASSERT_NEAR(shift, std::nearbyint(shift), 1e-12 * (1 + std::abs(x[k]) / L[k])) << x.transpose();
    }
  }
  EXPECT_NEAR(box.Wrap(Vec3(-0.5, 7.0, 11.5))[0], 1.5, 1e-15);
  EXPECT_NEAR(box.Wrap(Vec3(-0.5, 7.0, 11.5))[1], 1.0, 1e-15);
  EXPECT_NEAR(box.Wrap(Vec3(-0.5, 7.0, 11.5))[2], 0.5, 1e-14);
}

// --- Rng ---

TEST(Rng, PinnedStreamForSeed1) {
  // Computed once from this implementation (xoshiro256** seeded by splitmix64) and checked
  // against an independent Python implementation of both algorithms. If these change, every
  // seeded result of the program changes.
  Rng rng(1);
  EXPECT_EQ(rng.NextU64(), 0xb3f2af6d0fc710c5ULL);
  EXPECT_EQ(rng.NextU64(), 0x853b559647364ceaULL);
  EXPECT_EQ(rng.NextU64(), 0x92f89756082a4514ULL);
}

TEST(Rng, SameSeedSameStreamDifferentSeedsDiffer) {
  Rng a(42), b(42), c(43);
  int same_ac = 0;
  for (int k = 0; k < 1000; ++k) {
    const std::uint64_t x = a.NextU64(), y = b.NextU64(), z = c.NextU64();
    ASSERT_EQ(x, y);
    same_ac += (x == z);
  }
  EXPECT_EQ(same_ac, 0);
  // Derived draws are reproducible too (Normal keeps a spare).
  Rng d(7), e(7);
  for (int k = 0; k < 1001; ++k) ASSERT_EQ(d.Normal(), e.Normal());
  for (int k = 0; k < 100; ++k) ASSERT_EQ(d.Below(17), e.Below(17));
}

TEST(Rng, UniformMoments) {
  Rng rng(2024);
  const int n = 1000000;
  double s = 0, s2 = 0, lo = 1, hi = 0;
  for (int k = 0; k < n; ++k) {
    const double u = rng.Uniform();
    s += u;
    s2 += u * u;
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  const double mean = s / n, var = s2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.5, 0.002);
  EXPECT_NEAR(var, 1.0 / 12.0, 0.002);
  EXPECT_GE(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  // Uniform(lo, hi) is an affine map of Uniform().
  Rng a(5), b(5);
  for (int k = 0; k < 100; ++k) ASSERT_DOUBLE_EQ(a.Uniform(-3.0, 5.0), -3.0 + 8.0 * b.Uniform());
}

TEST(Rng, NormalMoments) {
  Rng rng(99);
  const int n = 1000000;
  double s = 0, s2 = 0, s4 = 0;
  for (int k = 0; k < n; ++k) {
    const double z = rng.Normal();
    s += z;
    s2 += z * z;
    s4 += z * z * z * z;
  }
  const double mean = s / n, var = s2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 0.003);
  EXPECT_NEAR(var, 1.0, 0.005);
  EXPECT_NEAR(s4 / n, 3.0, 0.05);  // Gaussian kurtosis (std error ~0.01)
}

TEST(Rng, BelowIsUnbiasedChiSquare) {
  Rng rng(314);
  const int n = 1000000, bins = 10;
  std::vector<int> count(bins, 0);
  for (int k = 0; k < n; ++k) {
    const std::uint64_t v = rng.Below(bins);
    ASSERT_LT(v, std::uint64_t(bins));
    ++count[v];
  }
  double chi2 = 0;
  const double expect = double(n) / bins;
  for (int c : count) chi2 += (c - expect) * (c - expect) / expect;
  EXPECT_LT(chi2, 27.88);  // 99.9 % quantile of chi-square with 9 degrees of freedom
  EXPECT_EQ(rng.Below(0), 0u);
  EXPECT_EQ(rng.Below(1), 0u);
}

TEST(Rng, BelowHasNoModuloBiasForHugeN) {
  // n ~ (2/3) 2^64: plain NextU64() % n would put 2/3 of the draws below n/2.
  Rng rng(2718);
  const std::uint64_t n = (~std::uint64_t(0) / 3) * 2;
  const int draws = 200000;
  int low = 0;
  for (int k = 0; k < draws; ++k) {
    const std::uint64_t v = rng.Below(n);
    ASSERT_LT(v, n);
    low += (v < n / 2);
  }
  EXPECT_NEAR(double(low) / draws, 0.5, 0.006);  // std error 0.0011
}

// --- SizeDistribution ---

TEST(SizeDistribution, BidisperseExactLargeCount) {
  Rng rng(3);
  for (auto [n, f] : std::vector<std::pair<std::size_t, double>>{
           {1000, 0.5}, {1001, 0.3}, {7, 0.5}, {10, 0.0}, {10, 1.0}, {12345, 0.123}}) {
    SizeDistribution d;
    d.kind = SizeDistribution::Kind::kBidisperse;
    d.radius = 2e-4;
    d.large_fraction = f;
    d.size_ratio = 1.4;
    const auto r = d.Sample(n, rng);
    ASSERT_EQ(r.size(), n);
    std::size_t large = 0, small = 0;
    for (double x : r) {
      if (x == 2e-4 * 1.4) ++large;
      else if (x == 2e-4) ++small;
    }
    EXPECT_EQ(large, static_cast<std::size_t>(std::llround(n * f))) << n << " " << f;
    EXPECT_EQ(large + small, n);
  }
}

TEST(SizeDistribution, BidisperseOrderIsShuffled) {
  Rng rng(4);
  SizeDistribution d = SizeDistribution::Parse("bi:0.5:2", 1.0);
  const auto r = d.Sample(1000, rng);
  int large_first_half = 0;
  for (int i = 0; i < 500; ++i) large_first_half += (r[i] == 2.0);
  EXPECT_GT(large_first_half, 200);  // unshuffled would give 500; shuffled ~250 +- 11
  EXPECT_LT(large_first_half, 300);
}

void Moments(const std::vector<double>& r, double* mean, double* rel_std) {
  double s = 0, s2 = 0;
  for (double x : r) s += x;
  const double m = s / r.size();
  for (double x : r) s2 += (x - m) * (x - m);
  *mean = m;
  *rel_std = std::sqrt(s2 / (r.size() - 1)) / m;
}

TEST(SizeDistribution, UniformMoments) {
  Rng rng(5);
  SizeDistribution d = SizeDistribution::Parse("uniform:0.2", 1e-4);
  const auto r = d.Sample(100000, rng);
  double mean, rs;
  Moments(r, &mean, &rs);
  EXPECT_NEAR(mean, 1e-4, 0.01 * 1e-4);
  EXPECT_NEAR(rs, 0.2, 0.03 * 0.2);
  const double w = std::sqrt(3.0) * 0.2;
  for (double x : r) {
    ASSERT_GE(x, 1e-4 * (1 - w) * (1 - 1e-12));
    ASSERT_LE(x, 1e-4 * (1 + w) * (1 + 1e-12));
  }
}

TEST(SizeDistribution, GaussianMomentsAndTruncation) {
  Rng rng(6);
  const double p = 0.15, R = 1e-4;
  SizeDistribution d = SizeDistribution::Parse("gauss:0.15", R);
  const auto r = d.Sample(100000, rng);
  double mean, rs;
  Moments(r, &mean, &rs);
  EXPECT_NEAR(mean, R, 0.01 * R);
  EXPECT_NEAR(rs, p, 0.03 * p);
  // Truncation at +-3 sigma shrinks the std by sqrt(1 - 6 phi(3)/(2 Phi(3) - 1)) = 0.98659.
  EXPECT_NEAR(rs / p, 0.98659, 0.01);
  for (double x : r) {
    ASSERT_GE(x, R * (1 - 3 * p) * (1 - 1e-12));
    ASSERT_LE(x, R * (1 + 3 * p) * (1 + 1e-12));
    ASSERT_GT(x, 0.0);
  }
}

TEST(SizeDistribution, MonoAndList) {
  Rng rng(7);
  SizeDistribution d = SizeDistribution::Parse("mono", 3e-4);
  for (double x : d.Sample(50, rng)) ASSERT_EQ(x, 3e-4);
  SizeDistribution l;
  l.kind = SizeDistribution::Kind::kList;
  l.radii = {1.0, 2.0, 3.0};
  EXPECT_EQ(l.Sample(7, rng), (std::vector<double>{1, 2, 3, 1, 2, 3, 1}));
}

TEST(SizeDistribution, ParseAcceptsDocumentedSpecs) {
  SizeDistribution d = SizeDistribution::Parse("bi:0.3:1.4", 1e-4);
  EXPECT_EQ(d.kind, SizeDistribution::Kind::kBidisperse);
  EXPECT_DOUBLE_EQ(d.large_fraction, 0.3);
  EXPECT_DOUBLE_EQ(d.size_ratio, 1.4);
  EXPECT_DOUBLE_EQ(d.radius, 1e-4);
  d = SizeDistribution::Parse("uniform:0.1", 2e-4);
  EXPECT_EQ(d.kind, SizeDistribution::Kind::kUniform);
  EXPECT_DOUBLE_EQ(d.polydispersity, 0.1);
  EXPECT_DOUBLE_EQ(d.radius, 2e-4);
  d = SizeDistribution::Parse("gauss:0.05", 1e-4);
  EXPECT_EQ(d.kind, SizeDistribution::Kind::kGaussian);
  EXPECT_DOUBLE_EQ(d.polydispersity, 0.05);
  d = SizeDistribution::Parse("gaussian:0.05", 1e-4);
  EXPECT_EQ(d.kind, SizeDistribution::Kind::kGaussian);
  d = SizeDistribution::Parse("mono", 1e-4);
  EXPECT_EQ(d.kind, SizeDistribution::Kind::kMonodisperse);
  EXPECT_EQ(SizeDistribution::Parse("bi:0.5:1.4", 1e-4).Describe(), "bi:0.5:1.4");
}

TEST(SizeDistribution, ParseRejectsBadSpecs) {
  for (const char* bad : {"bi:1.5:1.4", "gauss:-0.1", "foo", "bi:0.5", "", "bi:0.5:0.9",
                          "uniform:abc", "uniform:0.1x", "gauss:0.4", "uniform:0.6", "mono:1",
                          "bi:0.5:1.4:2", "gauss:nan"})
    EXPECT_THROW(SizeDistribution::Parse(bad, 1e-4), Error) << "'" << bad << "'";
  EXPECT_THROW(SizeDistribution::Parse("mono", -1e-4), Error);
  EXPECT_THROW(SizeDistribution::Parse("mono", std::nan("")), Error);
}

TEST(SizeDistribution, IsValidRejectsBadRadius) {
  SizeDistribution d;
  std::string why;
  EXPECT_TRUE(d.IsValid(&why));
  d.radius = std::nan("");
  EXPECT_FALSE(d.IsValid(&why));
  EXPECT_FALSE(why.empty());
  d.radius = -1e-4;
  EXPECT_FALSE(d.IsValid(nullptr));
  d.radius = 0.0;
  EXPECT_FALSE(d.IsValid(nullptr));
  d.radius = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(d.IsValid(nullptr));
  SizeDistribution l;
  l.kind = SizeDistribution::Kind::kList;
  EXPECT_FALSE(l.IsValid(nullptr));  // empty list
  l.radii = {1.0, std::nan(""), 2.0};
  EXPECT_FALSE(l.IsValid(nullptr));
  l.radii = {1.0, -2.0};
  EXPECT_FALSE(l.IsValid(nullptr));
  Rng rng(1);
  EXPECT_THROW(l.Sample(3, rng), Error);
}

// --- CellList ---

using PairMap = std::map<std::pair<std::size_t, std::size_t>, Vec3>;

PairMap BruteForce(const Box& box, const std::vector<Vec3>& x, double cutoff) {
  PairMap out;
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t j = i + 1; j < x.size(); ++j) {
      const Vec3 d = box.MinimumImage(x[j] - x[i]);
      if (d.norm() < cutoff) out[{i, j}] = d;
    }
  return out;
}

void CheckCellList(const Box& box, std::size_t n, double cutoff, std::uint64_t seed) {
  Rng rng(seed);
  const Vec3 L = box.Lengths();
  std::vector<Vec3> x(n);
  // Some points outside the primary cell: the cell list must wrap them itself.
  for (auto& p : x)
    for (int k = 0; k < 3; ++k) p[k] = rng.Uniform(-1.5, 2.5) * L[k];
  const PairMap expect = BruteForce(box, x, cutoff);
  PairMap got;
  std::size_t calls = 0;
  CellList cl(box, x, cutoff);
  cl.ForEachPair([&](std::size_t i, std::size_t j, const Vec3& d) {
    ++calls;
    ASSERT_LT(i, j);
    got[{i, j}] = d;
  });
  EXPECT_EQ(calls, got.size()) << "a pair was reported more than once";
  ASSERT_EQ(got.size(), expect.size());
  for (const auto& [key, d] : expect) {
    auto it = got.find(key);
    ASSERT_NE(it, got.end()) << "missing pair " << key.first << "," << key.second;
    EXPECT_LT((it->second - d).norm(), 1e-12 * L.maxCoeff());
  }
  EXPECT_GT(expect.size(), 0u);
}

TEST(CellList, MatchesBruteForceThreeCells) {
  // floor(L/rc) = 3, 3, 9
  CheckCellList(Box::Orthorhombic(3.3, 4.1, 10.0), 400, 1.05, 21);
}

TEST(CellList, MatchesBruteForceFourCells) {
  CheckCellList(Box::Orthorhombic(4.3, 4.5, 5.0), 500, 1.05, 22);
}

TEST(CellList, MatchesBruteForceManyCells) {
  CheckCellList(Box::Orthorhombic(20.0, 15.0, 12.5), 3000, 1.0, 23);
  CheckCellList(Box::Orthorhombic(1e-3, 2e-3, 1.5e-3), 2000, 1.1e-4, 24);  // SI units
}

TEST(CellList, MatchesBruteForceSmallBox) {
  // Fewer than 3 cells along x: falls back to all pairs.
  CheckCellList(Box::Orthorhombic(2.5, 6.0, 6.0), 300, 1.0, 25);
  // Cutoff beyond half the box: still one (minimum) image per pair.
  CheckCellList(Box::Cubic(1.5), 60, 1.0, 26);
}

TEST(CellList, HugeSparseBoxDoesNotAllocateCellsPerVolume) {
  // 1e5 cutoffs per side would mean 1e15 cells; the list must stay proportional to N.
  const Box box = Box::Cubic(1e5);
  std::vector<Vec3> x = {Vec3(0.1, 0.1, 0.1), Vec3(0.6, 0.1, 0.1), Vec3(5e4, 5e4, 5e4),
                         Vec3(99999.9, 0.1, 0.1)};
  PairMap got;
  CellList cl(box, x, 1.0);
  cl.ForEachPair([&](std::size_t i, std::size_t j, const Vec3& d) { got[{i, j}] = d; });
  const PairMap expect = BruteForce(box, x, 1.0);
  ASSERT_EQ(got.size(), 3u);  // (0,1), (0,3) across the boundary, (1,3)
  ASSERT_EQ(expect.size(), 3u);
  for (const auto& [key, d] : expect) EXPECT_LT((got.at(key) - d).norm(), 1e-9);
  // Very elongated sparse box: 3 x 3 x 1e12 cutoffs.
  const Box rod = Box::Orthorhombic(3.5, 3.5, 1e12);
  std::vector<Vec3> y = {Vec3(0.2, 0.2, 0.0), Vec3(3.4, 0.2, 0.5), Vec3(1.0, 1.0, 5e11),
                         Vec3(0.3, 0.3, 1e12 - 0.3), Vec3(1.2, 1.0, 5e11 + 0.5)};
  PairMap got2;
  CellList(rod, y, 1.0).ForEachPair([&](std::size_t i, std::size_t j, const Vec3& d) { got2[{i, j}] = d; });
  const PairMap expect2 = BruteForce(rod, y, 1.0);
  ASSERT_EQ(expect2.size(), 4u);  // (0,1) across x, (0,3) and (1,3) across z, (2,4)
  ASSERT_EQ(got2.size(), expect2.size());
  for (const auto& [key, d] : expect2) EXPECT_LT((got2.at(key) - d).norm(), 1e-3);
}

TEST(CellList, RejectsNonPositiveCutoff) {
  std::vector<Vec3> x = {Vec3(0, 0, 0)};
  const Box box = Box::Cubic(1.0);
  EXPECT_THROW(CellList(box, x, 0.0), Error);
  EXPECT_THROW(CellList(box, x, -1.0), Error);
  EXPECT_THROW(CellList(box, x, std::nan("")), Error);
}

// In a triclinic cell every pair closer than the cutoff is found once, with the shortest image
// (brute force: every pair, images in [-2, 2]^3), for cells from nearly cubic to strongly tilted,
// and (tilt xy = 1.3 Ly: the x faces 2.9 apart, half of it below the cutoff) all pairs.
TEST(CellList, TriclinicFindsEveryPairWithItsShortestImage) {
  for (const Vec3 t : {Vec3(0.05, 0.0, 0.0), Vec3(0.4, -0.3, 0.2), Vec3(-0.5, 0.5, -0.5), Vec3(1.3, 0.0, 0.0)}) {
    const Box box = Box::Triclinic(6.0, 5.0, 7.0, t[0] * 5.0, t[1] * 7.0, t[2] * 7.0);
    Rng rng(5);
    std::vector<Vec3> x(400);
    for (Vec3& v : x) v = box.FromFractional(Vec3(rng.Uniform(-0.5, 1.5), rng.Uniform(0, 1), rng.Uniform(0, 1)));
    const double rc = 0.9;
    std::map<std::pair<std::size_t, std::size_t>, Vec3> want;
    for (std::size_t i = 0; i < x.size(); ++i)
      for (std::size_t j = i + 1; j < x.size(); ++j)
        for (int a = -2; a <= 2; ++a)
          for (int b = -2; b <= 2; ++b)
            for (int c = -2; c <= 2; ++c) {
              const Vec3 d = x[j] - x[i] + box.h() * Vec3(a, b, c);
              const auto it = want.find({i, j});
              if (d.norm() < rc && (it == want.end() || d.norm() < it->second.norm())) want[{i, j}] = d;
            }
    std::map<std::pair<std::size_t, std::size_t>, Vec3> got;
    CellList(box, x, rc).ForEachPair([&](std::size_t i, std::size_t j, const Vec3& d) {
      EXPECT_TRUE(got.emplace(std::make_pair(i, j), d).second) << "pair found twice";
    });
    ASSERT_GT(want.size(), 100u);
    ASSERT_EQ(got.size(), want.size());
    for (const auto& [key, d] : want) EXPECT_LT((got.at(key) - d).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace jampack
