// Verlet list oracles: same pairs as brute force (random polydisperse points, several box
// shapes, unwrapped positions), rebuild exactly when a particle moved more than skin/2 or the
// box / radii / particle count changed, completeness for contacts between rebuilds.
#include "jampack/neighbor/verlet_list.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"

#include <gtest/gtest.h>

#include <set>
#include <utility>

namespace jampack {
namespace {

using PairSet = std::set<std::pair<std::size_t, std::size_t>>;

// n random points in an Lx x Ly x Lz box, radii uniform in [0.5, 1] * rmax; some positions are
// shifted by whole box lengths (unwrapped) to exercise the minimum image.
Packing RandomPacking(std::size_t n, const Vec3& L, double rmax, std::uint64_t seed) {
  Rng rng(seed);
  Packing p;
  p.box = Box::Orthorhombic(L[0], L[1], L[2]);
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 x(rng.Uniform(0, L[0]), rng.Uniform(0, L[1]), rng.Uniform(0, L[2]));
    if (i % 7 == 0) x[i % 3] += (i % 2 ? -1.0 : 2.0) * L[i % 3];
    p.position.push_back(x);
    p.radius.push_back(rng.Uniform(0.5, 1.0) * rmax);
  }
  return p;
}

PairSet BruteForce(const Packing& p, double skin) {
  PairSet s;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double rc = p.radius[i] + p.radius[j] + skin;
      if (p.box.MinimumImage(p.position[j] - p.position[i]).norm() < rc) s.insert({i, j});
    }
  return s;
}

PairSet ListPairs(const VerletList& v) {
  PairSet s;
  for (const NeighborPair& q : v.pairs()) {
    EXPECT_LT(q.i, q.j);
    s.insert({q.i, q.j});
  }
  EXPECT_EQ(s.size(), v.size()) << "duplicate pairs";
  return s;
}

TEST(Verlet, MatchesBruteForce) {
  struct Case { std::size_t n; Vec3 L; double rmax, skin; };
  const Case cases[] = {
      {600, Vec3(1.0, 1.0, 1.0), 0.04, 0.02},   // many cells
      {400, Vec3(1.0, 0.6, 1.4), 0.05, 0.01},   // non-cubic
      {300, Vec3(1.0, 1.0, 1.0), 0.1, 0.05},    // 4 cells per direction
      {60, Vec3(0.5, 0.5, 0.5), 0.1, 0.04},     // 2 cells: all-pairs fallback
      {200, Vec3(1.0, 1.0, 1.0), 0.05, 0.0},    // zero skin
  };
  std::uint64_t seed = 1;
  for (const Case& c : cases) {
    const Packing p = RandomPacking(c.n, c.L, c.rmax, seed++);
    VerletList v(c.skin);
    v.Build(p);
    const PairSet expect = BruteForce(p, c.skin);
    EXPECT_GT(expect.size(), 0u);
    EXPECT_EQ(ListPairs(v), expect) << "n = " << c.n << ", skin = " << c.skin;
    for (std::size_t k = 1; k < v.size(); ++k) {  // sorted by (i, j)
      const NeighborPair& a = v.pairs()[k - 1];
      const NeighborPair& b = v.pairs()[k];
      EXPECT_TRUE(a.i < b.i || (a.i == b.i && a.j < b.j));
    }
    EXPECT_FALSE(v.NeedsRebuild(p));
    EXPECT_EQ(v.build_count(), 1u);
  }
}

TEST(Verlet, RebuildAfterMoreThanHalfSkin) {
  const double skin = 0.02;
  Packing p = RandomPacking(300, Vec3(1, 1, 1), 0.04, 11);
  VerletList v(skin);
  EXPECT_TRUE(v.NeedsRebuild(p));  // never built
  EXPECT_TRUE(v.Update(p));
  const Packing ref = p;
  const Vec3 dir = Vec3(1, -2, 2).normalized();
  p.position[17] = ref.position[17] + 0.499 * skin * dir;
  EXPECT_FALSE(v.NeedsRebuild(p)) << "moved 0.499 skin < skin/2";
  p.position[17] = ref.position[17] + 0.49 * skin * dir;
  p.position[250] = ref.position[250] - 0.49 * skin * dir;
  EXPECT_FALSE(v.NeedsRebuild(p));
  EXPECT_FALSE(v.Update(p));
  p.position[250] = ref.position[250] - 0.501 * skin * dir;
  EXPECT_TRUE(v.NeedsRebuild(p));
  EXPECT_TRUE(v.Update(p));
  EXPECT_FALSE(v.NeedsRebuild(p));
  EXPECT_EQ(v.build_count(), 2u);
  // The reference is the new build: moving back by 0.501 skin triggers again.
  p.position[250] = ref.position[250];
  EXPECT_TRUE(v.NeedsRebuild(p));
}

TEST(Verlet, WrappingIsNotMoving) {
  Packing p = RandomPacking(100, Vec3(1, 1, 1), 0.05, 12);
  VerletList v(0.01);
  v.Build(p);
  for (Vec3& x : p.position) x += Vec3(1.0, -2.0, 3.0);  // whole box lengths
  EXPECT_FALSE(v.NeedsRebuild(p));
  for (Vec3& x : p.position) x = p.box.Wrap(x);
  EXPECT_FALSE(v.NeedsRebuild(p));
}

TEST(Verlet, BoxRadiiOrCountChangeTriggersRebuild) {
  const Packing p = RandomPacking(100, Vec3(1, 1, 1), 0.05, 13);
  VerletList v(0.01);
  v.Build(p);
  Packing q = p;
  q.box = p.box.Scaled(1.0 + 1e-12);  // tiny affine compression/dilation
  EXPECT_TRUE(v.NeedsRebuild(q));
  q = p;
  q.box = Box::Orthorhombic(1.0, 1.0, 1.0 - 1e-9);
  EXPECT_TRUE(v.NeedsRebuild(q));
  q = p;
  q.radius[3] *= 1.001;
  EXPECT_TRUE(v.NeedsRebuild(q));
  q = p;
  q.radius.pop_back();
  q.position.pop_back();
  EXPECT_TRUE(v.NeedsRebuild(q));
  EXPECT_FALSE(v.NeedsRebuild(p));
}

// Between rebuilds (every particle moved <= skin/2) every contact is in the list.
TEST(Verlet, CompleteForContactsBetweenRebuilds) {
  const double skin = 0.03;
  Packing p = RandomPacking(500, Vec3(1, 1, 1), 0.05, 14);
  VerletList v(skin);
  v.Build(p);
  Rng rng(99);
  std::size_t rebuilds = 0;
  for (int step = 0; step < 40; ++step) {
    for (Vec3& x : p.position) x += 0.0015 * Vec3(rng.Normal(), rng.Normal(), rng.Normal());
    if (v.Update(p)) ++rebuilds;
    const PairSet listed = ListPairs(v);
    for (const auto& c : BruteForce(p, 0.0))
      ASSERT_TRUE(listed.count(c)) << "contact " << c.first << "-" << c.second << " missing at step " << step;
  }
  EXPECT_GT(rebuilds, 0u);
  EXPECT_LT(rebuilds, 40u);
}

// NeedsRebuildAffine under a strained box (compression along z, expansion along x, the
// positions remapped affinely as the DEM does, plus random motion): every contact is in the
// list at every step, and the list is rebuilt far less often than the box changes.
TEST(Verlet, AffineCriterionKeepsTheListCompleteUnderStrain) {
  const double skin = 0.03;
  for (const double rate : {1e-4, 2e-3}) {
    Packing p = RandomPacking(500, Vec3(1, 1, 1), 0.05, 16);
    for (Vec3& x : p.position) x = p.box.Wrap(x);
    VerletList v(skin);
    v.Build(p);
    Rng rng(7);
    std::size_t rebuilds = 0;
    const int steps = 60;
    for (int step = 0; step < steps; ++step) {
      const Vec3 f(1.0 + 0.5 * rate, 1.0, 1.0 - rate);
      const Vec3 L = p.box.Lengths().cwiseProduct(f);
      p.box = Box::Orthorhombic(L[0], L[1], L[2]);
      for (Vec3& x : p.position) x = p.box.Wrap((x + 0.001 * Vec3(rng.Normal(), rng.Normal(), rng.Normal())).cwiseProduct(f));
      EXPECT_TRUE(v.NeedsRebuild(p));  // the plain criterion rebuilds on any box change
      if (v.NeedsRebuildAffine(p)) {
        v.Build(p);
        ++rebuilds;
      }
      const PairSet listed = ListPairs(v);
      for (const auto& c : BruteForce(p, 0.0))
        ASSERT_TRUE(listed.count(c)) << "contact " << c.first << "-" << c.second << " missing at step " << step
                                     << " (rate " << rate << ")";
    }
    EXPECT_GT(rebuilds, 0u) << rate;
    EXPECT_LT(rebuilds, std::size_t(steps / 3)) << rate;
  }
  // Unchanged box: the same decision as NeedsRebuild; a box too short for the search radius or
  // no longer orthorhombic: rebuild (Build then reports it).
  Packing p = RandomPacking(100, Vec3(1, 1, 1), 0.05, 17);
  VerletList v(0.01);
  v.Build(p);
  EXPECT_FALSE(v.NeedsRebuildAffine(p));
  p.position[5] += Vec3(0.006, 0.0, 0.0);
  EXPECT_TRUE(v.NeedsRebuildAffine(p));
  p.position[5] -= Vec3(0.006, 0.0, 0.0);
  Packing q = p;
  q.box = Box::Orthorhombic(1.0, 1.0, 0.2);
  EXPECT_TRUE(v.NeedsRebuildAffine(q));
  q = p;
  Mat3 h = p.box.h();
  h(0, 1) = 1e-6;
  q.box = Box::FromMatrix(h);
  EXPECT_TRUE(v.NeedsRebuildAffine(q));
}

TEST(Verlet, RejectsBadInput) {
  EXPECT_THROW(VerletList(-1.0), Error);
  EXPECT_THROW(VerletList(NAN), Error);
  Packing p = RandomPacking(20, Vec3(1, 1, 1), 0.2, 15);
  VerletList v(0.2);  // 2*0.2 + 0.2 > 0.5
  EXPECT_THROW(v.Build(p), Error);
  VerletList ok(0.05);
  EXPECT_NO_THROW(ok.Build(p));  // 0.45 < 0.5
  Mat3 h = p.box.h();
  h(0, 1) = 0.1;
  p.box = Box::FromMatrix(h);
  EXPECT_NO_THROW(ok.Build(p));  // triclinic: the x faces 0.995 apart, 0.45 < 0.4975
  h(0, 1) = 0.5;
  p.box = Box::FromMatrix(h);
  EXPECT_THROW(ok.Build(p), Error);  // 0.45 > 0.447
  Packing empty;
  EXPECT_THROW(ok.Build(empty), Error);
}

}  // namespace
}  // namespace jampack
