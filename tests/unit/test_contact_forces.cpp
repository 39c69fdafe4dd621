// StateContactForces: the Hertz forces of a hand-built configuration equal the analytic formula
// (also across the periodic boundary), an equilibrium FCC crystal has zero net contact force on
// every particle and coordination 12, stored forces are used for a hard-sphere state, and the
// geometric contacts otherwise.
#include "jampack/analysis/contact_forces.h"
#include "jampack/core/error.h"
#include "support/lattice.h"

#include <gtest/gtest.h>

#include <cmath>

namespace jampack {
namespace {

using testing_support::Fcc;
using testing_support::FccTouching;

// F = (4/3) E* sqrt(R*) delta^(3/2), E* = E / (2 (1 - nu^2)), E = 2 G (1 + nu): written out here,
// independently of HertzEvaluator.
double AnalyticHertz(double G, double nu, double ri, double rj, double delta) {
  const double E = 2.0 * G * (1.0 + nu);
  const double e_star = E / (2.0 * (1.0 - nu * nu));
  const double r_star = ri * rj / (ri + rj);
  return 4.0 / 3.0 * e_star * std::sqrt(r_star) * std::pow(delta, 1.5);
}

ContactLaw Hertz(double G, double nu) {
  ContactLaw law;
  law.kind = ContactLaw::kHertz;
  law.material.shear_modulus = G;
  law.material.poisson = nu;
  return law;
}

TEST(contact_forces, HertzPairsEqualTheAnalyticForce) {
  // Three spheres in a 2 mm box: 0-1 overlap along x, 0-2 overlap across the z faces.
  const double L = 2e-3, r0 = 1e-4, r1 = 1.5e-4, r2 = 0.8e-4;
  const double d01 = 2e-6, d02 = 5e-7;  // overlaps [m]
  State st;
  st.packing.box = Box::Cubic(L);
  st.packing.radius = {r0, r1, r2};
  st.packing.position = {Vec3(1e-3, 1e-3, 0.5e-4), Vec3(1e-3 + r0 + r1 - d01, 1e-3, 0.5e-4),
                         Vec3(1e-3, 1e-3, 0.5e-4 - (r0 + r2 - d02) + L)};
  const ContactLaw law = Hertz(29e9, 0.2);
  const auto c = StateContactForces(st, law);
  ASSERT_EQ(c.size(), 2u);
  for (const PairContact& k : c) {
    ASSERT_EQ(k.i, 0u);
    const double rj = k.j == 1 ? r1 : r2, delta = k.j == 1 ? d01 : d02;
    EXPECT_NEAR(k.overlap / delta, 1.0, 1e-9);
    EXPECT_NEAR(k.normal_force / AnalyticHertz(29e9, 0.2, r0, rj, delta), 1.0, 1e-8) << "pair 0-" << k.j;
    EXPECT_NEAR(k.branch.norm(), r0 + rj - delta, 1e-18);
    // The branch vector points to the image of j that touches i.
    const Vec3 image = st.packing.position[k.j] + st.packing.box.h() * k.shift;
    EXPECT_LT((image - st.packing.position[0] - k.branch).norm(), 1e-18);
  }
  EXPECT_EQ(c[0].j == 2 ? c[0].shift : c[1].shift, Vec3(0, 0, -1));
  const auto z = ContactCoordination(3, c);
  EXPECT_EQ(z, (std::vector<int>{2, 1, 1}));
  EXPECT_EQ(ContactRattlers(3, c), (std::vector<char>{1, 1, 1}));
}

TEST(contact_forces, CompressedFccIsInBalanceWithCoordination12) {
  const double R = 1e-4;
  State st;
  st.packing = Fcc(3, FccTouching(R) * (1.0 - 1e-3), R);  // every nearest pair overlaps by 1e-3 * 2R
  const auto c = StateContactForces(st, Hertz(29e9, 0.2));
  const std::size_t n = st.packing.size();
  ASSERT_EQ(c.size(), 6 * n);  // 12 neighbours, each pair counted once
  std::vector<Vec3> net(n, Vec3::Zero());
  double f_mean = 0.0;
  for (const PairContact& k : c) {
    const Vec3 f = k.normal_force * k.branch.normalized();  // on j from i
    net[k.j] += f;
    net[k.i] -= f;
    f_mean += k.normal_force / static_cast<double>(c.size());
  }
  EXPECT_GT(f_mean, 0.0);
  // Round-off: overlaps 2e-7 m from positions ~1e-3 m carry relative errors ~1e-12.
  for (std::size_t i = 0; i < n; ++i) EXPECT_LT(net[i].norm(), 1e-10 * f_mean) << "particle " << i;
  for (int zi : ContactCoordination(n, c)) EXPECT_EQ(zi, 12);
  for (char r : ContactRattlers(n, c)) EXPECT_EQ(r, 0);
}

TEST(contact_forces, HardSphereStateUsesStoredForcesThenGeometry) {
  const double R = 1e-4;
  State st;
  st.packing = Fcc(2, FccTouching(R) * (1.0 + 1e-12), R);  // touching within 1e-9, no overlap
  const std::size_t n = st.packing.size();
  const ContactLaw law = Hertz(29e9, 0.2);

  // No stored forces: the geometric contacts, zero force, 12 each.
  const auto geo = StateContactForces(st, law);
  ASSERT_EQ(geo.size(), 6 * n);
  for (const PairContact& k : geo) {
    EXPECT_EQ(k.normal_force, 0.0);
    EXPECT_NEAR(k.branch.norm(), 2 * R, 1e-15);
    EXPECT_LT(k.overlap, 0.0);
    const Vec3 image = st.packing.position[k.j] + st.packing.box.h() * k.shift;
    EXPECT_LT((image - st.packing.position[k.i] - k.branch).norm(), 1e-18);
  }
  for (int zi : ContactCoordination(n, geo)) EXPECT_EQ(zi, 12);

  // Stored forces (as imported): those contacts, in (i, j) order, with their forces; stored as
  // (j, i) the shift is reversed.
  st.contacts.push_back({5, 1, -geo[0].shift, 0.25, Vec3::Zero()});
  st.contacts.push_back({Index(geo[0].i), Index(geo[0].j), geo[0].shift, 0.5, Vec3::Zero()});
  st.contacts.push_back({2, 3, Vec3::Zero(), 0.0, Vec3::Zero()});  // no force: left out
  const auto stored = StateContactForces(st, law);
  ASSERT_EQ(stored.size(), 2u);
  EXPECT_EQ(stored[0].i, geo[0].i);
  EXPECT_EQ(stored[0].j, geo[0].j);
  EXPECT_EQ(stored[0].normal_force, 0.5);
  EXPECT_LT((stored[0].branch - geo[0].branch).norm(), 1e-18);
  EXPECT_EQ(stored[1].i, 1u);
  EXPECT_EQ(stored[1].j, 5u);
  EXPECT_EQ(stored[1].normal_force, 0.25);

  st.contacts.push_back({0, 99, Vec3::Zero(), 1.0, Vec3::Zero()});
  EXPECT_THROW(StateContactForces(st, law), Error);
}

TEST(contact_forces, BadInput) {
  State st;
  st.packing = Fcc(2, FccTouching(1e-4), 1e-4);
  ContactLaw law = Hertz(-1.0, 0.2);
  EXPECT_THROW(StateContactForces(st, law), Error);
  PairContact c;
  c.i = 0;
  c.j = 40;
  EXPECT_THROW(ContactCoordination(32, {c}), Error);
}

}  // namespace
}  // namespace jampack
