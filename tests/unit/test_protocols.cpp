// Compression protocol oracles:
//  - a perfect FCC crystal compressed affinely to phi has the analytic Hertz pressure (derived
//    below) to 1e-9, an isotropic stress tensor and 12 contacts per grain;
//  - CompressToPressure on a small random packing (N = 100, random placement relaxed below
//    jamming) hits the target pressure to 1e-6 relative, from below (compression through
//    jamming) and from above (decompression);
//  - p(phi) increases strictly along a short ladder of CompressToPhi steps;
//  - the contact network written to State::contacts reproduces the virial pressure;
//  - a protocol out of minimisations ends on kMinimizationBudget after exactly that many;
//  - bad inputs throw Error with a message that names the problem.
#include "jampack/soft/protocols.h"

#include "jampack/core/error.h"
#include "jampack/core/rng.h"

#include "support/expect_error.h"
#include "support/lattice.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace jampack {
namespace {

const double kR = 1e-4;  // [m]

Packing Fcc(int cells, double a, double R) { return testing_support::Fcc(cells, a, R); }

// 100 equal spheres placed at random at phi = 0.55 and relaxed with the Hertz law: below
// jamming every overlap opens, leaving a random unjammed packing (overlaps < 1e-9 R).
State RandomUnjammed(std::uint64_t seed) {
  State st;
  Packing& p = st.packing;
  const double L = std::cbrt(100 * 4.0 / 3.0 * M_PI * kR * kR * kR / 0.55);
  p.box = Box::Cubic(L);
  Rng rng(seed);
  for (int i = 0; i < 100; ++i) {
    p.radius.push_back(kR);
    p.position.push_back(Vec3(rng.Uniform(0, L), rng.Uniform(0, L), rng.Uniform(0, L)));
  }
  const MinimizerSummary m = Minimize(ProtocolMinimizerDefaults(), ContactLaw{}, p);
  EXPECT_EQ(m.termination, Termination::kConverged) << m.message;
  EXPECT_TRUE(m.unjammed);
  EXPECT_LT(m.max_overlap, 1e-8);
  return st;
}

// Virial pressure recomputed from State::contacts: p = sum F_n |d| / (3V), d = x_j + h s - x_i.
double PressureFromContacts(const State& st) {
  double w = 0.0;
  for (const Contact& c : st.contacts) {
    const Vec3 d = st.packing.position[c.j] + st.packing.box.h() * c.shift - st.packing.position[c.i];
    w += c.normal_force * d.norm();
  }
  return w / (3.0 * st.packing.box.Volume());
}

void Print(const CompressionSummary& s) {
  std::printf("  %s\n  %s\n", s.BriefReport().c_str(), s.message.c_str());
}

// Uniform compression of FCC (lattice constant a, nearest-neighbour distance r = a/sqrt(2),
// 12 neighbours, 4 grains per cubic cell of volume a^3). Every bond has the same overlap
// delta = 2R - r and force F = (4/3) E* sqrt(R/2) delta^(3/2) (R* = R/2), and no grain feels a
// net force, so no relaxation happens. Virial: p = (1/3V) sum_bonds F r = (1/3V) (6N) F r, with
// V = N a^3 / 4:  p = 8 F r / a^3 = 4 sqrt(2) F / a^2.  phi = 4 (4/3 pi R^3) / a^3.
TEST(Protocols, FccCompressionGivesAnalyticPressure) {
  const double a0 = 2.0 * std::sqrt(2.0) * kR;  // touching
  State st;
  st.packing = Fcc(3, a0, kR);
  const double phi0 = M_PI / (3.0 * std::sqrt(2.0));
  ASSERT_NEAR(st.packing.PackingFraction(), phi0, 1e-14);
  CompressToPhiOptions o;
  o.target_phi = 0.75;
  o.max_step = 2e-3;
  const CompressionSummary s = CompressToPhi(o, st);
  Print(s);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_EQ(s.minimizations, 5);  // ceil((0.75 - 0.7405) / 2e-3) steps
  EXPECT_NEAR(s.phi, 0.75, 1e-14);

  const double a = a0 * std::cbrt(phi0 / 0.75);
  const double r = a / std::sqrt(2.0);
  const double delta = 2.0 * kR - r;
  const double estar = EffectiveYoungModulus(o.law.material);
  const double F = 4.0 / 3.0 * estar * std::sqrt(kR / 2.0) * std::pow(delta, 1.5);
  const double p = 4.0 * std::sqrt(2.0) * F / (a * a);
  std::printf("  delta/R = %.6e, p = %.12g Pa, analytic %.12g Pa, relative %.3e\n", delta / kR,
              s.pressure, p, s.pressure / p - 1.0);
  EXPECT_NEAR(s.pressure / p, 1.0, 1e-9);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(s.stress(i, i) / p, 1.0, 1e-9);
    for (int j = 0; j < 3; ++j)
      if (i != j) {
        EXPECT_LT(std::abs(s.stress(i, j)), 1e-9 * p);
      }
  }
  EXPECT_EQ(s.contacts, 6u * 108u);
  EXPECT_DOUBLE_EQ(s.z_mean, 12.0);
  EXPECT_DOUBLE_EQ(s.z_nonrattler, 12.0);
  EXPECT_EQ(s.rattler_fraction, 0.0);
  EXPECT_EQ(s.isostatic_excess, 6 * 108 - (3 * 107 + 1));
  EXPECT_NEAR(s.max_overlap, delta / kR, 1e-9);
  const double energy = 6.0 * 108 * 8.0 / 15.0 * estar * std::sqrt(kR / 2.0) * std::pow(delta, 2.5);
  EXPECT_NEAR(s.energy / energy, 1.0, 1e-9);
  ASSERT_EQ(st.contacts.size(), s.contacts);
  EXPECT_NEAR(PressureFromContacts(st) / p, 1.0, 1e-9);
  for (const Contact& c : st.contacts) EXPECT_NEAR(c.normal_force / F, 1.0, 1e-9);
}

// Target below jamming, reached from a hard-sphere packing: compress through phi_J.
TEST(Protocols, CompressToPressureFromBelow) {
  State st = RandomUnjammed(7);
  CompressToPressureOptions o;
  o.target_pressure = 1e5;  // p/E* = 2.8e-6
  o.max_step = 0.01;
  const CompressionSummary s = CompressToPressure(o, st);
  Print(s);
  for (const CompressionPoint& pt : s.history)
    std::printf("    phi %.10f  p %.9g Pa  residual %.2g  iterations %lld\n", pt.phi, pt.pressure,
                pt.residual, static_cast<long long>(pt.iterations));
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_LT(std::abs(s.pressure / o.target_pressure - 1.0), 1e-6);
  EXPECT_LT(s.residual, 1e-10);
  EXPECT_GT(s.phi, 0.62);
  EXPECT_LT(s.phi, 0.68);
  EXPECT_FALSE(s.unjammed);
  // Just above jamming: nearly isostatic among non-rattlers, a few rattlers at most.
  EXPECT_GE(s.isostatic_excess, 0);
  EXPECT_LT(s.rattler_fraction, 0.15);
  EXPECT_GT(s.z_nonrattler, 6.0);
  EXPECT_LT(s.z_nonrattler, 7.0);
  ASSERT_EQ(st.contacts.size(), s.contacts);
  EXPECT_NEAR(PressureFromContacts(st) / s.pressure, 1.0, 1e-12);
  EXPECT_NEAR(st.packing.PackingFraction(), s.phi, 1e-15);
}

// A protocol that runs out of minimisations says so by its own name (not a minimiser's iteration
// budget, nor the hard spheres' event budget), after exactly max_minimizations of them, and
// leaves the state at a point it minimised (force balance there).
TEST(Protocols, MinimizationBudgetIsNamedAndCounted) {
  State st = RandomUnjammed(7);
  CompressUniaxialOptions o;
  o.target_sigma_zz = 1e5;
  o.max_strain_step = 1e-3;
  o.max_minimizations = 3;  // from phi 0.55 in strain steps of at most 1e-3, jamming is far away
  const CompressionSummary s = CompressUniaxial(o, st);
  EXPECT_EQ(s.termination, Termination::kMinimizationBudget) << s.message;
  EXPECT_STREQ(TerminationName(s.termination), "minimization-budget");
  EXPECT_NE(s.message.find("minimisation budget exhausted"), std::string::npos) << s.message;
  EXPECT_EQ(s.minimizations, 3);
  EXPECT_LT(s.phi, 0.6);
  EXPECT_TRUE(s.unjammed);
}

// Target reached by decompressing an over-compressed glass.
TEST(Protocols, CompressToPressureFromAbove) {
  State st = RandomUnjammed(8);
  CompressToPhiOptions up;
  up.target_phi = 0.68;
  up.max_step = 0.02;
  const CompressionSummary c = CompressToPhi(up, st);
  Print(c);
  ASSERT_EQ(c.termination, Termination::kConverged) << c.message;
  ASSERT_GT(c.pressure, 1e6);
  CompressToPressureOptions o;
  o.target_pressure = 1e6;
  o.max_step = 0.01;
  const CompressionSummary s = CompressToPressure(o, st);
  Print(s);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_LT(std::abs(s.pressure / o.target_pressure - 1.0), 1e-6);
  EXPECT_LT(s.phi, 0.68);
  EXPECT_LT(s.residual, 1e-10);
}

// Both routes to a pressure target reach it from an unjammed start (phi = 0.55): the default
// one enthalpy minimisation (box size a variable) and, with relax_box = false, the bracketing in
// phi of fixed-box minimisations. Each ends at the target to 1e-6, in force balance and jammed;
// the enthalpy route in exactly one minimisation; the two packings (different minima of one
// landscape) jam within 0.01 of each other in phi.
TEST(Protocols, CompressToPressureBothRoutes) {
  double phi[2];
  for (int route = 0; route < 2; ++route) {
    State st = RandomUnjammed(7);
    CompressToPressureOptions o;
    o.target_pressure = 1e5;
    o.max_step = 0.01;
    o.relax_box = route == 0;
    const CompressionSummary s = CompressToPressure(o, st);
    Print(s);
    ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
    EXPECT_LT(std::abs(s.pressure / o.target_pressure - 1.0), 1e-6);
    EXPECT_LT(s.residual, 1e-10);
    EXPECT_GE(s.isostatic_excess, 0);
    if (route == 0) {
      EXPECT_EQ(s.minimizations, 1);
    } else {
      EXPECT_GT(s.minimizations, 1);
    }
    phi[route] = s.phi;
  }
  EXPECT_NEAR(phi[0], phi[1], 0.01);
}

// p(phi) along a ladder of small compression steps from a jammed packing: strictly
// increasing (by > 5 % per step). Steps of 2e-4 in phi (affine contact strain ~7e-5, below the
// ~1e-4 R overlaps at 1e5 Pa) stay in the packing's basin. Larger steps can trigger real
// rearrangements of so small a packing, with a stress drop or even unjamming: measured at
// 2e-3, seeds 1-9, 3 of 9 ladders drop with either route to the 1e5 Pa start (enthalpy
// minimisation or phi bracketing), with every minimiser; at 2e-4 none does.
TEST(Protocols, PressureIncreasesAlongLadder) {
  State st = RandomUnjammed(9);
  CompressToPressureOptions start;
  start.target_pressure = 1e5;
  start.max_step = 0.01;
  start.relative_tolerance = 1e-3;
  const CompressionSummary s0 = CompressToPressure(start, st);
  ASSERT_EQ(s0.termination, Termination::kConverged) << s0.message;
  double phi = s0.phi, p = s0.pressure;
  for (int k = 0; k < 5; ++k) {
    CompressToPhiOptions o;
    o.target_phi = phi + 2e-4;
    const CompressionSummary s = CompressToPhi(o, st);
    std::printf("  phi %.6f  p %.6g Pa  z %.3f\n", s.phi, s.pressure, s.z_nonrattler);
    ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
    EXPECT_GT(s.pressure, p * 1.05) << "at phi " << s.phi;
    phi = s.phi;
    p = s.pressure;
  }
}

// Decompression of the same crystal: from phi 0.76 down to 0.745 in affine steps the grains stay
// on their lattice sites, so the pressure is the analytic one at 0.745 (as in the compression
// above); below the touching phi (0.7405) every contact opens, and the packing is unjammed with
// p = 0 exactly.
TEST(Protocols, FccDecompressionGivesAnalyticPressureAndUnjamsBelowTouching) {
  const double a0 = 2.0 * std::sqrt(2.0) * kR;  // touching
  const double phi0 = M_PI / (3.0 * std::sqrt(2.0));
  State st;
  st.packing = Fcc(3, a0, kR);
  CompressToPhiOptions o;
  o.target_phi = 0.76;
  o.max_step = 2e-3;
  ASSERT_EQ(CompressToPhi(o, st).termination, Termination::kConverged);
  o.target_phi = 0.745;
  const CompressionSummary s = CompressToPhi(o, st);
  Print(s);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_EQ(s.minimizations, 8);  // ceil((0.76 - 0.745) / 2e-3) steps
  EXPECT_NEAR(s.phi_initial, 0.76, 1e-14);
  EXPECT_NEAR(s.phi, 0.745, 1e-14);
  const double a = a0 * std::cbrt(phi0 / 0.745);
  const double delta = 2.0 * kR - a / std::sqrt(2.0);
  const double F = 4.0 / 3.0 * EffectiveYoungModulus(o.law.material) * std::sqrt(kR / 2.0) * std::pow(delta, 1.5);
  const double p = 4.0 * std::sqrt(2.0) * F / (a * a);
  std::printf("  p = %.12g Pa, analytic %.12g Pa, relative %.3e\n", s.pressure, p, s.pressure / p - 1.0);
  EXPECT_NEAR(s.pressure / p, 1.0, 1e-9);
  EXPECT_EQ(s.contacts, 6u * 108u);
  EXPECT_FALSE(s.unjammed);
  ASSERT_EQ(st.contacts.size(), s.contacts);
  EXPECT_NEAR(PressureFromContacts(st) / p, 1.0, 1e-9);

  o.target_phi = 0.73;
  const CompressionSummary u = CompressToPhi(o, st);
  Print(u);
  ASSERT_EQ(u.termination, Termination::kConverged) << u.message;
  EXPECT_NEAR(u.phi, 0.73, 1e-14);
  EXPECT_TRUE(u.unjammed);
  EXPECT_EQ(u.contacts, 0u);
  EXPECT_EQ(u.pressure, 0.0);
  EXPECT_TRUE(st.contacts.empty());
}

using testing_support::ExpectThrowWith;

TEST(Protocols, BadInputsThrowClearly) {
  State base;
  base.packing = Fcc(3, 2.0 * std::sqrt(2.0) * kR * 1.01, kR);  // phi = 0.7188, no contact

  CompressToPhiOptions o;
  o.target_phi = 0.95;
  ExpectThrowWith([&] { State s = base; CompressToPhi(o, s); }, "target phi must be in (0, 0.9]");
  o.target_phi = 0.75;
  o.law.material.shear_modulus = -1.0;
  ExpectThrowWith([&] { State s = base; CompressToPhi(o, s); }, "shear modulus");
  o.law = ContactLaw{};
  o.max_step = 0.0;
  ExpectThrowWith([&] { State s = base; CompressToPhi(o, s); }, "max step");
  o.max_step = 1e-3;
  o.minimizer.force_tolerance = -1.0;
  ExpectThrowWith([&] { State s = base; CompressToPhi(o, s); }, "force tolerance");

  CompressToPressureOptions q;
  q.target_pressure = -5.0;
  ExpectThrowWith([&] { State s = base; CompressToPressure(q, s); }, "target pressure must be finite and > 0 Pa");
  q.target_pressure = 0.0;
  ExpectThrowWith([&] { State s = base; CompressToPressure(q, s); }, "target pressure");
  q.target_pressure = 1e5;
  q.law.material.poisson = 0.6;
  ExpectThrowWith([&] { State s = base; CompressToPressure(q, s); }, "Poisson ratio");
  q.law = ContactLaw{};
  q.relative_tolerance = 0.0;
  ExpectThrowWith([&] { State s = base; CompressToPressure(q, s); }, "relative tolerance");

  // Overlap beyond the Hertz range: FCC with delta/R = 0.15 on every bond.
  State over;
  over.packing = Fcc(3, std::sqrt(2.0) * (2.0 - 0.15) * kR, kR);
  CompressToPhiOptions ok;
  ok.target_phi = 0.9;
  ExpectThrowWith([&] { CompressToPhi(ok, over); }, "exceeds 0.1 (Hertz contact law invalid there)");
  CompressToPressureOptions okp;
  okp.target_pressure = 1e5;
  ExpectThrowWith([&] { CompressToPressure(okp, over); }, "input overlap delta/R = 0.15");
  // ... but the harmonic law has no such limit (FCC with delta/R = 0.12, phi = 0.8915).
  CompressToPhiOptions harm;
  harm.law.kind = ContactLaw::kHarmonic;
  harm.law.epsilon = 1e-6;
  State over2;
  over2.packing = Fcc(3, std::sqrt(2.0) * (2.0 - 0.12) * kR, kR);
  harm.target_phi = over2.packing.PackingFraction();
  EXPECT_NO_THROW(CompressToPhi(harm, over2));

  // Invalid state.
  State broken = base;
  broken.packing.radius.pop_back();
  ExpectThrowWith([&] { CompressToPhi(ok, broken); }, "compress to phi:");
}

}  // namespace
}  // namespace jampack
