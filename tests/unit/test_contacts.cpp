// Contact network oracles: FCC at contact, vacancy, recursive rattler removal, gap tolerance,
// overlaps, minimum gap across periodic boundaries.
#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"

#include "support/lattice.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>

namespace jampack {
namespace {

// FCC crystal at contact: lattice constant a = 2 sqrt(2) R, cells^3 cubic cells, 4 per cell.
Packing Fcc(int cells, double R) { return testing_support::Fcc(cells, testing_support::FccTouching(R), R, 0.0); }

TEST(Contacts, FccAtContact) {
  const Packing p = Fcc(4, 1e-4);
  ASSERT_EQ(p.size(), 256u);
  const ContactNetwork net = FindContacts(p);
  const long n = 256;
  EXPECT_EQ(net.pairs.size(), 6u * n);
  ASSERT_EQ(net.degree.size(), 256u);
  for (int d : net.degree) ASSERT_EQ(d, 12);
  EXPECT_EQ(net.n_rattlers, 0u);
  EXPECT_EQ(net.n_nonrattlers, 256u);
  EXPECT_EQ(net.contacts_nonrattler, 6u * n);
  EXPECT_DOUBLE_EQ(net.z_mean, 12.0);
  EXPECT_DOUBLE_EQ(net.z_nonrattler, 12.0);
  EXPECT_DOUBLE_EQ(net.rattler_fraction, 0.0);
  EXPECT_EQ(net.isostatic_excess, 6 * n - 3 * (n - 1) - 1);
  ASSERT_EQ(net.gap.size(), net.pairs.size());
  for (std::size_t c = 0; c < net.pairs.size(); ++c) {
    ASSERT_LT(net.pairs[c].first, net.pairs[c].second);
    ASSERT_LT(std::abs(net.gap[c]), 1e-12);
    if (c > 0) ASSERT_LT(net.pairs[c - 1], net.pairs[c]);  // sorted, no duplicates
  }
}

TEST(Contacts, FccWithVacancy) {
  Packing p = Fcc(4, 1.0);
  const Vec3 removed = p.position[100];
  p.position.erase(p.position.begin() + 100);
  p.radius.erase(p.radius.begin() + 100);
  const ContactNetwork net = FindContacts(p);
  const long n = 255;
  EXPECT_EQ(net.pairs.size(), 6u * 256 - 12);
  int with11 = 0, with12 = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double r = p.box.MinimumImage(p.position[i] - removed).norm();
    if (std::abs(r - 2.0) < 1e-9) {
      EXPECT_EQ(net.degree[i], 11) << i;  // a neighbour of the vacancy lost one contact
      ++with11;
    } else {
      EXPECT_EQ(net.degree[i], 12) << i;
      ++with12;
    }
    EXPECT_FALSE(net.rattler[i]);
  }
  EXPECT_EQ(with11, 12);
  EXPECT_EQ(with12, 255 - 12);
  EXPECT_EQ(net.n_rattlers, 0u);
  EXPECT_EQ(net.contacts_nonrattler, 6u * 256 - 12);
  EXPECT_EQ(net.isostatic_excess, (6 * 256 - 12) - 3 * (n - 1) - 1);
  EXPECT_DOUBLE_EQ(net.z_mean, 2.0 * (6 * 256 - 12) / 255.0);
}

// Octahedron of 6 spheres (each touches its 4 non-opposite vertices: a rigid core with 4
// contacts per sphere), plus X on the (+x,+y,+z) face touching 3 vertices, plus Y touching only
// X. Y is a rattler (1 contact); removing it leaves X with 3, so X is a rattler too; the core
// vertices X touched drop from 5 to 4 contacts and stay.
Packing OctahedronWithChain(const Vec3& centre, double L) {
  const double R = 1.0, s = std::sqrt(2.0) * R;
  Packing p;
  p.box = Box::Cubic(L);
  const Vec3 v[6] = {Vec3(s, 0, 0), Vec3(0, s, 0), Vec3(0, 0, s),
                     Vec3(-s, 0, 0), Vec3(0, -s, 0), Vec3(0, 0, -s)};
  for (const Vec3& x : v) p.position.push_back(centre + x);
  const Vec3 n = Vec3(1, 1, 1).normalized();
  const Vec3 face = (v[0] + v[1] + v[2]) / 3.0;
  const double h = std::sqrt(4.0 * R * R - (v[0] - face).squaredNorm());
  const Vec3 x = face + h * n;
  p.position.push_back(centre + x);                // 6 = X
  p.position.push_back(centre + x + 2.0 * R * n);  // 7 = Y
  p.radius.assign(8, R);
  return p;
}

void CheckOctahedronChain(const Packing& p) {
  ContactNetworkOptions opt;
  opt.gap_tolerance = 1e-9;
  const ContactNetwork net = FindContacts(p, opt);
  EXPECT_EQ(net.pairs.size(), 16u);  // 12 octahedron edges + 3 (X-face) + 1 (X-Y)
  EXPECT_EQ(net.degree, (std::vector<int>{5, 5, 5, 4, 4, 4, 4, 1}));
  EXPECT_EQ(net.rattler, (std::vector<char>{0, 0, 0, 0, 0, 0, 1, 1}));
  EXPECT_EQ(net.n_rattlers, 2u);
  EXPECT_EQ(net.n_nonrattlers, 6u);
  EXPECT_EQ(net.contacts_nonrattler, 12u);
  EXPECT_DOUBLE_EQ(net.z_mean, 4.0);
  EXPECT_DOUBLE_EQ(net.z_nonrattler, 4.0);
  EXPECT_DOUBLE_EQ(net.rattler_fraction, 0.25);
  EXPECT_EQ(net.isostatic_excess, 12 - (3 * 5 + 1));
}

TEST(Contacts, RecursiveRattlerRemoval) {
  CheckOctahedronChain(OctahedronWithChain(Vec3(50, 50, 50), 100.0));
}

TEST(Contacts, RecursiveRattlerRemovalAcrossBoundary) {
  // Same cluster straddling the periodic corner of a small box (still > 3 cutoffs wide).
  CheckOctahedronChain(OctahedronWithChain(Vec3(0.3, 0.2, 19.9), 20.0));
}

TEST(Contacts, ThresholdZeroAndAllRattlers) {
  Packing p = OctahedronWithChain(Vec3(50, 50, 50), 100.0);
  ContactNetworkOptions opt;
  opt.min_contacts = 0;
  ContactNetwork net = FindContacts(p, opt);
  EXPECT_EQ(net.n_rattlers, 0u);
  EXPECT_EQ(net.contacts_nonrattler, 16u);
  opt.min_contacts = 5;  // core spheres with 4 contacts go, and then everything collapses
  net = FindContacts(p, opt);
  EXPECT_EQ(net.n_rattlers, 8u);
  EXPECT_EQ(net.n_nonrattlers, 0u);
  EXPECT_EQ(net.contacts_nonrattler, 0u);
  EXPECT_EQ(net.z_nonrattler, 0.0);
  EXPECT_EQ(net.isostatic_excess, 0);
  EXPECT_DOUBLE_EQ(net.rattler_fraction, 1.0);
}

// Independent oracle: the non-rattlers are the min_contacts-core of the contact graph; compute
// it by repeated full sweeps and compare on a random configuration with many marginal spheres.
TEST(Contacts, RattlersMatchRepeatedSweeps) {
  Rng rng(77);
  Packing p;
  p.box = Box::Orthorhombic(12.0, 10.0, 9.0);
  for (int i = 0; i < 600; ++i) {
    p.position.emplace_back(rng.Uniform(0, 12), rng.Uniform(0, 10), rng.Uniform(0, 9));
    p.radius.push_back(rng.Uniform(0.45, 0.65));
  }
  ContactNetworkOptions opt;
  opt.gap_tolerance = 0.05;
  const ContactNetwork net = FindContacts(p, opt);
  const std::size_t n = p.size();
  // Brute-force contacts.
  std::set<std::pair<std::size_t, std::size_t>> pairs;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      const double s = p.radius[i] + p.radius[j];
      if (p.box.MinimumImage(p.position[j] - p.position[i]).norm() - s < opt.gap_tolerance * s)
        pairs.insert({i, j});
    }
  using PairSet = std::set<std::pair<std::size_t, std::size_t>>;
  ASSERT_EQ(PairSet(net.pairs.begin(), net.pairs.end()), pairs);
  std::vector<char> gone(n, 0);
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<int> c(n, 0);
    for (const auto& [i, j] : pairs)
      if (!gone[i] && !gone[j]) ++c[i], ++c[j];
    for (std::size_t i = 0; i < n; ++i)
      if (!gone[i] && c[i] < opt.min_contacts) gone[i] = 1, changed = true;
  }
  EXPECT_EQ(net.rattler, gone);
  std::size_t nr = 0;
  for (char g : gone) nr += g;
  EXPECT_GT(nr, 10u);       // the configuration does exercise removal...
  EXPECT_LT(nr, n - 10u);   // ...and keeps a core
  EXPECT_EQ(net.n_rattlers, nr);
}

TEST(Contacts, GapTolerance) {
  for (double R : {1.0, 1e-4}) {
    Packing p;
    p.box = Box::Cubic(10.0 * R);
    const Vec3 dir = Vec3(1, 2, -2) / 3.0;
    p.position = {Vec3(5, 5, 5) * R, Vec3(5, 5, 5) * R + 2.0 * R * (1 + 0.5e-9) * dir};
    p.radius = {R, R};
    ContactNetworkOptions opt;
    opt.gap_tolerance = 1e-9;
    ContactNetwork net = FindContacts(p, opt);
    ASSERT_EQ(net.pairs.size(), 1u) << R;
    EXPECT_NEAR(net.gap[0], 0.5e-9, 1e-15);
    EXPECT_EQ(net.degree, (std::vector<int>{1, 1}));
    opt.gap_tolerance = 1e-10;
    net = FindContacts(p, opt);
    EXPECT_EQ(net.pairs.size(), 0u) << R;
    EXPECT_EQ(net.z_mean, 0.0);
  }
  // Unequal radii: the tolerance is relative to R_i + R_j = 3.
  Packing q;
  q.box = Box::Cubic(20.0);
  q.position = {Vec3(1, 1, 1), Vec3(1, 1, 1 + 3.0 * (1 + 0.5e-9))};
  q.radius = {1.0, 2.0};
  ContactNetworkOptions opt;
  EXPECT_EQ(FindContacts(q, opt).pairs.size(), 1u);
  opt.gap_tolerance = 1e-10;
  EXPECT_EQ(FindContacts(q, opt).pairs.size(), 0u);
}

TEST(Contacts, OverlapsCount) {
  Packing p;
  p.box = Box::Cubic(10.0);
  // 0-1 overlap by a quarter of R_i+R_j (across the x boundary), 2 far away.
  p.position = {Vec3(0.25, 5, 5), Vec3(9.75 - 1.0, 5, 5), Vec3(5, 1, 1)};
  p.radius = {1.0, 1.0, 1.0};
  ContactNetworkOptions opt;
  opt.gap_tolerance = 0.0;
  const ContactNetwork net = FindContacts(p, opt);
  ASSERT_EQ(net.pairs.size(), 1u);
  EXPECT_EQ(net.pairs[0], (std::pair<std::size_t, std::size_t>(0, 1)));
  EXPECT_NEAR(net.gap[0], -0.25, 1e-14);
  EXPECT_EQ(net.degree, (std::vector<int>{1, 1, 0}));
  EXPECT_EQ(net.n_rattlers, 3u);
}

TEST(Contacts, OptionsValidation) {
  ContactNetworkOptions opt;
  std::string why;
  EXPECT_TRUE(opt.IsValid(&why));
  opt.gap_tolerance = -1e-9;
  EXPECT_FALSE(opt.IsValid(&why));
  EXPECT_FALSE(why.empty());
  opt.gap_tolerance = std::nan("");
  EXPECT_FALSE(opt.IsValid(nullptr));
  opt.gap_tolerance = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(opt.IsValid(nullptr));
  opt.gap_tolerance = 1e-9;
  opt.min_contacts = -1;
  EXPECT_FALSE(opt.IsValid(nullptr));
  const Packing p = Fcc(3, 1.0);
  EXPECT_THROW(FindContacts(p, opt), Error);
  Packing bad = Fcc(3, 1.0);
  bad.radius.pop_back();
  EXPECT_THROW(FindContacts(bad), Error);
  EXPECT_THROW(MinimumGap(bad), Error);
}

// Brute-force smallest relative gap over all pairs.
double BruteMinGap(const Packing& p, std::size_t* bi, std::size_t* bj) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double s = p.radius[i] + p.radius[j];
      const double g = (p.box.MinimumImage(p.position[j] - p.position[i]).norm() - s) / s;
      if (g < best) best = g, *bi = i, *bj = j;
    }
  return best;
}

TEST(MinimumGap, FindsPlantedPairAcrossBoundary) {
  Rng rng(5);
  Packing p;
  p.box = Box::Orthorhombic(20.0, 22.0, 24.0);
  // Random sequential addition with relative gaps >= 0.2, avoiding the planted pair's corner.
  while (p.size() < 150) {
    const Vec3 x(rng.Uniform(5.5, 14.5), rng.Uniform(0, 22), rng.Uniform(0, 24));
    const double r = rng.Uniform(0.8, 1.2);
    bool ok = true;
    for (std::size_t k = 0; k < p.size() && ok; ++k) {
      const double s = r + p.radius[k];
      ok = p.box.MinimumImage(p.position[k] - x).norm() > 1.2 * s;
    }
    if (ok) p.position.push_back(x), p.radius.push_back(r);
  }
  std::size_t bi, bj;
  const double background = BruteMinGap(p, &bi, &bj);
  ASSERT_GE(background, 0.2);
  GapReport g = MinimumGap(p);
  EXPECT_NEAR(g.min_relative_gap, background, 1e-12);
  EXPECT_EQ(g.i, bi);
  EXPECT_EQ(g.j, bj);
  // Plant a pair straddling the x = 0 face: relative gap 0.01 through the boundary only.
  p.position.emplace_back(0.4, 11.0, 12.0);
  p.radius.push_back(1.0);
  p.position.emplace_back(20.0 - (2.5 * 1.01 - 0.4), 11.0, 12.0);
  p.radius.push_back(1.5);
  g = MinimumGap(p);
  EXPECT_NEAR(g.min_relative_gap, 0.01, 1e-12);
  EXPECT_EQ(g.i, 150u);
  EXPECT_EQ(g.j, 151u);
  // Overlapping plant: negative gap.
  p.position.back() = Vec3(20.0 - (2.5 * 0.9 - 0.4), 11.0, 12.0);
  g = MinimumGap(p);
  EXPECT_NEAR(g.min_relative_gap, -0.1, 1e-12);
  EXPECT_EQ(g.i, 150u);
  EXPECT_EQ(g.j, 151u);
}

TEST(MinimumGap, InfiniteWhenNoNeighbour) {
  Packing p;
  p.box = Box::Cubic(100.0);
  p.position = {Vec3(10, 10, 10), Vec3(50, 50, 50), Vec3(10, 10, 90)};
  p.radius = {1.0, 1.0, 1.0};
  EXPECT_EQ(MinimumGap(p).min_relative_gap, std::numeric_limits<double>::infinity());
  Packing one;
  one.box = Box::Cubic(10.0);
  one.position = {Vec3(1, 1, 1)};
  one.radius = {1.0};
  EXPECT_EQ(MinimumGap(one).min_relative_gap, std::numeric_limits<double>::infinity());
  // FCC at contact: every nearest-neighbour gap is zero to rounding.
  EXPECT_NEAR(MinimumGap(Fcc(3, 1e-4)).min_relative_gap, 0.0, 1e-12);
}

}  // namespace
}  // namespace jampack
