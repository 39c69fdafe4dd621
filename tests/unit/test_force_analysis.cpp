// Force statistics (participation number, histograms, exponential / Gaussian fits) and force
// chains on hand-built configurations.
#include "jampack/analysis/force_chains.h"
#include "jampack/analysis/force_statistics.h"
#include "jampack/core/error.h"
#include "jampack/stiffness/moduli.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace jampack;

namespace {

std::vector<double> Samples(const char* kind, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::exponential_distribution<double> ex(1.0);
  std::normal_distribution<double> gauss(1.0, 0.3);
  std::vector<double> f(n);
  for (double& v : f) {
    if (std::string(kind) == "exp") v = ex(rng);
    else do v = gauss(rng); while (v < 0.0);
  }
  return f;
}

double HistogramMass(const ForceHistogram& h) {
  double mass = 0.0;
  for (std::size_t k = 0; k < h.density.size(); ++k) mass += h.density[k] * (h.hi[k] - h.lo[k]);
  return mass;
}

}  // namespace

TEST(ForceStatistics, EqualForcesHaveParticipationOne) {
  const std::vector<double> f(1000, 3.5);
  const ForceStatistics st = ComputeForceStatistics(f);
  EXPECT_DOUBLE_EQ(st.participation, 1.0);
  EXPECT_DOUBLE_EQ(st.ratio, 1.0);
  EXPECT_NEAR(ParticipationNumber(f), 1.0, 1e-13);  // sum of 1000 q^2: round-off only
  EXPECT_DOUBLE_EQ(st.mean, 3.5);
}

TEST(ForceStatistics, ExponentialSamplesHaveParticipationOneHalf) {
  const std::vector<double> f = Samples("exp", 1000000, 7);
  const ForceStatistics st = ComputeForceStatistics(f);
  EXPECT_NEAR(st.participation, 0.5, 0.003);
  // The tail fit recovers P(x) = e^{-x} (x = f/<f>, <f> = 1 within 1e-3).
  ASSERT_TRUE(st.exponential.valid);
  EXPECT_NEAR(st.exponential.rate, 1.0, 0.02);
  EXPECT_NEAR(st.exponential.amplitude, 1.0, 0.03);
  EXPECT_LT(st.exponential.quality, 3.0);  // reduced chi-square ~ 1: the form fits
  EXPECT_NEAR(st.exponential.tail_quality, st.exponential.quality, 1e-12);  // fitted over the tail itself
  // ln P is a straight line: the quadratic fit has no downward curvature (no Gaussian) or, if
  // it finds one, describes the tail far worse.
  EXPECT_TRUE(!st.gaussian.valid || st.gaussian.tail_quality > 10.0 * st.exponential.tail_quality)
      << st.gaussian.tail_quality;
  EXPECT_EQ(st.BetterFit(), "exponential");
}

TEST(ForceStatistics, GaussianSamplesPreferTheGaussianFit) {
  const std::vector<double> f = Samples("gauss", 200000, 11);
  ForceStatisticsOptions o;
  o.linear_max = 3.0;
  o.linear_bins = 30;
  const ForceStatistics st = ComputeForceStatistics(f, o);
  ASSERT_TRUE(st.gaussian.valid);
  // x = f/<f> with <f> ~ 1.0001 (truncation at 0 is 4 sigma away): centre 1, width 0.3.
  EXPECT_NEAR(st.gaussian.centre, 1.0, 0.01);
  EXPECT_NEAR(st.gaussian.width, 0.3, 0.01);
  EXPECT_LT(st.gaussian.quality, 3.0);
  EXPECT_GT(st.exponential.quality, 10.0 * st.gaussian.quality);
  EXPECT_GT(st.exponential.tail_quality, 10.0 * st.gaussian.tail_quality);
  EXPECT_EQ(st.BetterFit(), "gaussian");
  EXPECT_NEAR(st.participation, 1.0 / (1.0 + 0.09), 0.003);  // <x>^2/<x^2> = 1/(1 + w^2)
}

TEST(ForceStatistics, ParticipationIdentityAndHistogramNormalisation) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 2.0);
  std::vector<double> f(5000);
  for (double& v : f) v = u(rng) * u(rng);
  const ForceStatistics st = ComputeForceStatistics(f);
  // Pi from its definition (M sum q^2)^-1 equals <f>^2/<f^2>.
  EXPECT_NEAR(ParticipationNumber(f), st.participation, 1e-12 * st.participation);
  // Linear histogram: mass = fraction of forces below linear_max <f>; log histogram: all of them.
  std::size_t inside = 0;
  for (double v : f) inside += (v / st.mean < 5.0);
  EXPECT_NEAR(HistogramMass(st.linear), static_cast<double>(inside) / f.size(), 1e-12);
  EXPECT_NEAR(HistogramMass(st.log), 1.0, 1e-12);
  std::size_t total = 0;
  for (std::size_t c : st.log.count) total += c;
  EXPECT_EQ(total, f.size());
}

TEST(ForceStatistics, BadInputThrows) {
  EXPECT_THROW(ComputeForceStatistics({}), Error);
  EXPECT_THROW(ComputeForceStatistics({1.0, -1.0}), Error);
  EXPECT_THROW(ComputeForceStatistics({1.0, std::nan("")}), Error);
  EXPECT_THROW(ComputeForceStatistics({0.0, 0.0}), Error);
  ForceStatisticsOptions o;
  o.linear_bins = 1;
  EXPECT_THROW(ComputeForceStatistics({1.0}, o), Error);
  o = {};
  o.tail_from = 6.0;
  EXPECT_THROW(ComputeForceStatistics({1.0}, o), Error);
}

namespace {

// A periodic column of 6 grains along z (radius 1 mm, spacing 1.9 mm: every contact overlaps
// by 0.1 mm) carrying the load, plus lightly touching side pairs (overlap 0.01 mm, horizontal),
// one of them in the top layer. Forces from the Hertz law (glass).
struct Column {
  Packing packing;
  std::vector<PairContact> contacts;
  std::vector<double> force;
};

Column MakeColumn() {
  const double R = 1e-3, s = 1.9e-3;
  Column c;
  c.packing.box = Box::Orthorhombic(20e-3, 20e-3, 6 * s);
  for (int k = 0; k < 6; ++k) {
    c.packing.radius.push_back(R);
    c.packing.position.push_back(Vec3(10e-3, 10e-3, k * s));
  }
  const double side[3][3] = {{3e-3, 3e-3, 5e-3}, {16e-3, 4e-3, 2e-3}, {4e-3, 15e-3, 10.8e-3}};
  for (const auto& p : side) {
    c.packing.radius.push_back(R);
    c.packing.position.push_back(Vec3(p[0], p[1], p[2]));
    c.packing.radius.push_back(R);
    c.packing.position.push_back(Vec3(p[0] + 2 * R - 1e-5, p[1], p[2]));
  }
  ContactLaw law;  // Hertz, glass
  c.contacts = ForceContacts(c.packing, law);
  for (const PairContact& k : c.contacts) c.force.push_back(k.normal_force);
  return c;
}

}  // namespace

TEST(ForceChains, ColumnUnderLoadIsExactlyOneSpanningChain) {
  const Column c = MakeColumn();
  ASSERT_EQ(c.contacts.size(), 6u + 3u);  // 6 column contacts (periodic ring) + 3 side pairs
  const ForceChains fc = FindForceChains(c.packing, c.contacts, c.force);
  ASSERT_EQ(fc.chains.size(), 1u);
  EXPECT_EQ(fc.top_grains, 3u);  // column top grain and the side pair at z = 10.8 mm
  const ForceChain& ch = fc.chains[0];
  // From the top grain (z = 9.5 mm) down to z = 1.9 mm, the first grain in the bottom layer
  // [0, 2 mm).
  ASSERT_EQ(ch.grains.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) EXPECT_EQ(ch.grains[k], 5 - k);
  EXPECT_EQ(fc.chain_grains, 5u);
  EXPECT_EQ(fc.chain_contacts, 4u);
  EXPECT_NEAR(fc.grain_fraction, 5.0 / 12.0, 1e-15);
  // 4 of the 6 equal column forces of the 9 contacts carry the chain's load.
  const double fcol = c.force[0] > c.force.back() ? c.force[0] : c.force.back();
  double total = 0.0;
  for (double f : c.force) total += f;
  EXPECT_NEAR(fc.load_fraction, 4.0 * fcol / total, 1e-12);
  EXPECT_NEAR(ch.total_force, 4.0 * fcol, 1e-9 * fcol);
  EXPECT_EQ(fc.on_chain[1], 1);
  EXPECT_EQ(fc.on_chain[0], 0);
  EXPECT_EQ(fc.on_chain[6], 0);
}

TEST(ForceChains, NoChainAcrossTheColumn) {
  const Column c = MakeColumn();
  ForceChainOptions o;
  o.axis = 0;  // "down" along x: the column is vertical, nothing spans x
  EXPECT_EQ(FindForceChains(c.packing, c.contacts, c.force, o).chains.size(), 0u);
}

TEST(ForceChains, BadInputThrows) {
  const Column c = MakeColumn();
  std::vector<double> f = c.force;
  f.pop_back();
  EXPECT_THROW(FindForceChains(c.packing, c.contacts, f), Error);
  f = c.force;
  f[0] = -1.0;
  EXPECT_THROW(FindForceChains(c.packing, c.contacts, f), Error);
  ForceChainOptions o;
  o.axis = 3;
  EXPECT_THROW(FindForceChains(c.packing, c.contacts, c.force, o), Error);
  o = {};
  o.layer = 0.0;
  EXPECT_THROW(FindForceChains(c.packing, c.contacts, c.force, o), Error);
}
