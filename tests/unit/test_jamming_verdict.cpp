// The one jamming verdict (stiffness/jamming_verdict.h), against counts that geometry fixes:
//  - compressed FCC: every sphere has 12 soft contacts, N_c = 6N, so the isostatic excess is
//    6N - [3(N - 1) + 1] = 3N + 2 (hyperstatic), no rattlers, and the forces cancel by symmetry
//    (residual at round-off): JAMMED, for the Hertz and the harmonic law alike;
//  - compressed simple cubic: N_c = 3N, excess exactly 2: "isostatic" (the verdict does not yet
//    test shear stability, and says so);
//  - one displaced sphere in the FCC crystal: the net force on it is the sum of its contact
//    forces, far from zero: NOT JAMMED, not in force balance;
//  - FCC at exact contact (no overlap): a hard-sphere network with the same count, with the
//    reduced pressure quoted; an expanded crystal has no contacts: no rigid backbone;
//  - a Lubachevsky-Stillinger packing: the verdict's count equals FindContacts' (two routes);
//  - the packing that LocateJammingPoint returns is JAMMED with the bisection's own excess;
//  - bad options and a triclinic box are rejected.
#include "jampack/stiffness/jamming_verdict.h"

#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/soft/jamming_point.h"

#include "support/expect_error.h"
#include "support/hard_sphere.h"
#include "support/lattice.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace jampack {
namespace {

const double kR = 1e-4;  // [m]

bool StartsWith(const std::string& s, const std::string& head) { return s.rfind(head, 0) == 0; }

Packing CompressedFcc(double squeeze) {
  return testing_support::Fcc(2, testing_support::FccTouching(kR) * (1.0 - squeeze), kR);
}

ContactLaw Harmonic() {
  ContactLaw law;
  law.kind = ContactLaw::kHarmonic;
  law.epsilon = 1e-9;
  return law;
}

TEST(JammingVerdict, CompressedFccIsJammedHyperstaticForBothLaws) {
  const Packing p = CompressedFcc(1e-3);
  const long n = static_cast<long>(p.size());
  for (const ContactLaw& law : {ContactLaw{}, Harmonic()}) {
    const JammingVerdict v = AssessJamming(p, law);
    EXPECT_TRUE(v.soft);
    EXPECT_EQ(v.contacts, static_cast<std::size_t>(6 * n));
    EXPECT_EQ(v.n_rattlers, 0u);
    EXPECT_EQ(v.isostatic_excess, 3 * n + 2);
    EXPECT_DOUBLE_EQ(v.z_nonrattler, 12.0);
    EXPECT_LT(v.residual, 1e-10);  // round-off: eps L / delta ~ 5e-13 per contact, 12 contacts
    EXPECT_TRUE(v.jammed) << v.line;
    EXPECT_TRUE(StartsWith(v.line, "JAMMED: hyperstatic (excess " + std::to_string(3 * n + 2) + ")")) << v.line;
    EXPECT_NE(v.line.find("shear stability not tested"), std::string::npos) << v.line;
  }
}

TEST(JammingVerdict, SimpleCubicHasExcessTwo) {
  Packing p;
  const int cells = 4;
  const double a = 2.0 * kR * (1.0 - 1e-3);
  p.box = Box::Cubic(cells * a);
  for (int x = 0; x < cells; ++x)
    for (int y = 0; y < cells; ++y)
      for (int z = 0; z < cells; ++z) {
        p.position.push_back(a * Vec3(x + 0.5, y + 0.5, z + 0.5));
        p.radius.push_back(kR);
      }
  const JammingVerdict v = AssessJamming(p, ContactLaw{});
  EXPECT_EQ(v.contacts, 3u * p.size());
  EXPECT_EQ(v.isostatic_excess, 2);
  EXPECT_TRUE(v.jammed);
  EXPECT_TRUE(StartsWith(v.line, "JAMMED: isostatic (excess 2)")) << v.line;
}

TEST(JammingVerdict, DisplacedSphereIsNotInForceBalance) {
  Packing p = CompressedFcc(1e-3);
  p.position[0] += Vec3(1e-6 * kR, 3e-7 * kR, 0.0);
  const JammingVerdict v = AssessJamming(p, ContactLaw{});
  EXPECT_EQ(v.isostatic_excess, 3 * static_cast<long>(p.size()) + 2);  // the network is unchanged
  EXPECT_GT(v.residual, 1e-4);
  EXPECT_FALSE(v.jammed);
  EXPECT_TRUE(StartsWith(v.line, "NOT JAMMED: not in force balance")) << v.line;
}

TEST(JammingVerdict, HardSphereNetworksAndGas) {
  JammingVerdictOptions o;
  o.hard_sphere_reduced_pressure = 1e12;
  const Packing touching = CompressedFcc(0.0);
  const JammingVerdict v = AssessJamming(touching, ContactLaw{}, o);
  EXPECT_FALSE(v.soft);
  EXPECT_TRUE(std::isnan(v.residual));
  EXPECT_EQ(v.isostatic_excess, 3 * static_cast<long>(touching.size()) + 2);
  EXPECT_TRUE(v.jammed);
  EXPECT_TRUE(StartsWith(v.line, "JAMMED (hard spheres at reduced pressure 1e+12): hyperstatic")) << v.line;

  const JammingVerdict gas = AssessJamming(CompressedFcc(-0.05), ContactLaw{});
  EXPECT_EQ(gas.contacts, 0u);
  EXPECT_EQ(gas.n_nonrattlers, 0u);
  EXPECT_FALSE(gas.jammed);
  EXPECT_TRUE(StartsWith(gas.line, "NOT JAMMED: hard spheres, no rigid backbone")) << gas.line;
}

TEST(JammingVerdict, LubachevskyStillingerCountMatchesFindContacts) {
  const State st = testing_support::LsJammed(200, 3, kR);
  const ContactNetwork net = FindContacts(st.packing);
  const JammingVerdict v = AssessJamming(st.packing, ContactLaw{});
  EXPECT_FALSE(v.soft);
  EXPECT_EQ(v.contacts, net.pairs.size());
  EXPECT_EQ(v.n_rattlers, net.n_rattlers);
  EXPECT_EQ(v.isostatic_excess, net.isostatic_excess);
  EXPECT_EQ(v.jammed, net.n_nonrattlers > 0 && net.isostatic_excess >= 0) << v.line;
  EXPECT_EQ(v.line.find("hypostatic") != std::string::npos, net.isostatic_excess < 0) << v.line;
}

TEST(JammingVerdict, JammingPointPacking) {
  State st = testing_support::LsJammed(128, 5, kR);
  JammingPointOptions o;
  const JammingPointSummary s = LocateJammingPoint(o, st);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  const JammingVerdict v = AssessJamming(st.packing, o.law);
  EXPECT_TRUE(v.soft);
  EXPECT_TRUE(v.jammed) << v.line;
  EXPECT_EQ(v.isostatic_excess, s.isostatic_excess);
  EXPECT_NEAR(v.z_nonrattler, s.z_nonrattler, 1e-12);
  EXPECT_LE(v.residual, 1e-6);
}

TEST(JammingVerdict, RejectsBadOptionsAndTriclinicBoxes) {
  JammingVerdictOptions o;
  o.force_balance_tolerance = 0.0;
  testing_support::ExpectThrowWith([&] { AssessJamming(CompressedFcc(1e-3), ContactLaw{}, o); },
                                   "force balance tolerance");
  o = JammingVerdictOptions{};
  o.gap_tolerance = -1.0;
  testing_support::ExpectThrowWith([&] { AssessJamming(CompressedFcc(1e-3), ContactLaw{}, o); }, "gap tolerance");
  Packing p = CompressedFcc(1e-3);
  Mat3 h = p.box.h();
  h(0, 1) = 0.1 * h(0, 0);
  p.box = Box::FromMatrix(h);
  testing_support::ExpectThrowWith([&] { AssessJamming(p, ContactLaw{}); }, "orthorhombic");
}

}  // namespace
}  // namespace jampack
