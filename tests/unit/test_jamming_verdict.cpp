// The one jamming verdict (stiffness/jamming_verdict.h), against counts that geometry fixes:
//  - compressed FCC: every sphere has 12 soft contacts, N_c = 6N, so the isostatic excess is
//    6N - [3(N - 1) + 1] = 3N + 2 (hyperstatic), no rattlers, and the forces cancel by symmetry
//    (residual at round-off): JAMMED, for the Hertz and the harmonic law alike;
//  - compressed FCC is also stable: positive definite Hessian and relaxed C ("shear-stable");
//  - compressed simple cubic: N_c = 3N, excess exactly 2: "isostatic" by counting, but its
//    straight chains buckle (negative Hessian eigenvalues from the pre-stress): NOT JAMMED once
//    the stiffness matrix is tested;
//  - one displaced sphere in the FCC crystal: the net force on it is the sum of its contact
//    forces, far from zero: NOT JAMMED, not in force balance;
//  - FCC at exact contact (no overlap): a hard-sphere network with the same count, with the
//    reduced pressure quoted; an expanded crystal has no contacts: no rigid backbone;
//  - a Lubachevsky-Stillinger packing: the verdict's count equals FindContacts' (two routes);
//  - the packing that LocateJammingPoint returns is JAMMED with the bisection's own excess, and
//    its verdict given its moduli (the `moduli` command's route) is the same to the bit;
//  - bad options and a triclinic box are rejected.
#include "jampack/stiffness/jamming_verdict.h"

#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/soft/jamming_point.h"
#include "jampack/stiffness/moduli.h"

#include "support/expect_error.h"
#include "support/hard_sphere.h"
#include "support/lattice.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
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
    // FCC resists every strain: positive definite Hessian and relaxed C (cubic: C11 - C12 and
    // C44 > 0 under compression).
    EXPECT_TRUE(v.stability_tested);
    EXPECT_TRUE(v.hessian_positive_definite);
    EXPECT_TRUE(v.shear_stable);
    EXPECT_GT(v.c_min_eigenvalue, 0.0);
    EXPECT_TRUE(StartsWith(v.line, "JAMMED, shear-stable: hyperstatic (excess " + std::to_string(3 * n + 2) + ")"))
        << v.line;
    // Without the stiffness-matrix test the line says what it did not test.
    JammingVerdictOptions o;
    o.test_stability = false;
    const JammingVerdict u = AssessJamming(p, law, o);
    EXPECT_FALSE(u.stability_tested);
    EXPECT_TRUE(StartsWith(u.line, "JAMMED: hyperstatic (excess " + std::to_string(3 * n + 2) + ")")) << u.line;
    EXPECT_NE(u.line.find("shear stability not tested"), std::string::npos) << u.line;
  }
}

TEST(JammingVerdict, SimpleCubicHasExcessTwo) {
  const Packing p = testing_support::SimpleCubic(4, 2.0 * kR * (1.0 - 1e-3), kR);
  JammingVerdictOptions o;
  o.test_stability = false;
  const JammingVerdict v = AssessJamming(p, ContactLaw{}, o);
  EXPECT_EQ(v.contacts, 3u * p.size());
  EXPECT_EQ(v.isostatic_excess, 2);
  EXPECT_TRUE(v.jammed);
  EXPECT_TRUE(StartsWith(v.line, "JAMMED: isostatic (excess 2)")) << v.line;
  // The counting alone passes, but the compressed chains buckle: a transverse displacement
  // costs -F/r per contact (pre-stress) and nothing else, so the Hessian has negative
  // eigenvalues and the stiffness-matrix test says so.
  const JammingVerdict w = AssessJamming(p, ContactLaw{});
  EXPECT_TRUE(w.stability_tested);
  EXPECT_FALSE(w.jammed);
  EXPECT_TRUE(StartsWith(w.line, "NOT JAMMED: not a stable energy minimum")) << w.line;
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
  // Shear stability is moduli's rigidity test of the relaxed C; the line names the softest strain.
  const ModuliSummary m = ComputeModuli(ModuliOptions{}, st.packing);
  EXPECT_TRUE(v.stability_tested);
  EXPECT_EQ(v.hessian_positive_definite, m.positive_definite);
  EXPECT_EQ(v.shear_stable, m.rigid);
  EXPECT_DOUBLE_EQ(v.c_min_eigenvalue, m.min_eigenvalue);
  // Given those moduli (the `moduli` command's), the verdict is the same to the bit.
  const JammingVerdict w = AssessJamming(st.packing, o.law, {}, &m);
  EXPECT_EQ(w.line, v.line);
  EXPECT_EQ(w.hessian_positive_definite, v.hessian_positive_definite);
  EXPECT_EQ(w.shear_stable, v.shear_stable);
  EXPECT_EQ(w.c_min_eigenvalue, v.c_min_eigenvalue);
  EXPECT_EQ(w.c_max_eigenvalue, v.c_max_eigenvalue);
  EXPECT_EQ(w.unstable_strain, v.unstable_strain);
  if (v.shear_stable)
    EXPECT_TRUE(StartsWith(v.line, "JAMMED, shear-stable: ")) << v.line;
  else
    EXPECT_TRUE(StartsWith(v.line, "JAMMED, unstable to shear (" + v.unstable_strain + "): ")) << v.line;
  std::printf("  %s\n", v.line.c_str());
}

TEST(JammingVerdict, RejectsBadOptionsAndTooTiltedCells) {
  JammingVerdictOptions o;
  o.force_balance_tolerance = 0.0;
  testing_support::ExpectThrowWith([&] { AssessJamming(CompressedFcc(1e-3), ContactLaw{}, o); },
                                   "force balance tolerance");
  o = JammingVerdictOptions{};
  o.gap_tolerance = -1.0;
  testing_support::ExpectThrowWith([&] { AssessJamming(CompressedFcc(1e-3), ContactLaw{}, o); }, "gap tolerance");
  Packing p = CompressedFcc(1e-3);
  Mat3 h = p.box.h();
  h(0, 1) = 20.0 * h(0, 0);
  p.box = Box::FromMatrix(h);
  testing_support::ExpectThrowWith([&] { AssessJamming(p, ContactLaw{}); }, "too tilted");
}

// The same crystal in a cell tilted by one cube edge (xy = a: the images move by a lattice
// vector) gets the same verdict, excess and lowest eigenvalue of C.
TEST(JammingVerdict, TiltedCellOfTheSameCrystalGivesTheSameVerdict) {
  const Packing p = CompressedFcc(1e-3);
  Packing t = p;
  const Vec3 L = p.box.Lengths();
  t.box = Box::Triclinic(L[0], L[1], L[2], 0.5 * L[0], 0.0, 0.0);  // 2 cells: a = L / 2
  const JammingVerdict a = AssessJamming(p, ContactLaw{}), b = AssessJamming(t, ContactLaw{});
  std::printf("  %s\n  %s\n", a.line.c_str(), b.line.c_str());
  EXPECT_TRUE(b.jammed && b.shear_stable);
  EXPECT_EQ(a.contacts, b.contacts);
  EXPECT_EQ(a.isostatic_excess, b.isostatic_excess);
  EXPECT_NEAR(b.c_min_eigenvalue / a.c_min_eigenvalue, 1.0, 1e-9);
}

}  // namespace
}  // namespace jampack
