// Isostaticity of frictionless Hertz packings at jamming (label `validate`; ~65 s on the 2-core
// development machine, single-threaded, of which ~15 s stage 1 and ~50 s stage 2).
//
// N = 1000 equal glass spheres (R = 0.1 mm, E* = 36.25 GPa) are grown by Lubachevsky-Stillinger
// to phi = 0.63 (unjammed, no overlaps), then compressed quasi-statically with CompressToPressure
// (L-BFGS) through jamming. With N' non-rattlers (fewer than 4 contacts, removed recursively)
// and N_c contacts among them, a jammed periodic frictionless packing has
// N_c >= 3 (N' - 1) + 1, with equality (isostatic) as p -> 0 (physics.md section 3).
//
// The excess N_c - [3 (N' - 1) + 1] = N' (Z - Z_J) / 2 is NOT ~0 at p/E* = 1e-7 for N = 1000:
// Z - Z_c grows like z_0 Delta phi^(1/2) (O'Hern et al. 2003 report z_0 ~ 7.7 in 3-D), i.e.
// like (p/E*)^(1/3) for Hertz, and at p/E* = 1e-7 Delta phi ~ 6e-5, so one expects an excess of
// ~30 (measured 24). The test therefore checks, at p/E* = 1e-7: excess >= 0 and within a factor
// 3 of that prediction (Delta phi taken as the phi difference to the second stage); and after
// decompressing to p/E* = 1e-12, where the prediction is ~(1e-5)^(1/3) x 24 ~ 0.5: excess in
// {0, 1, 2} (measured 0).
#include "jampack/soft/protocols.h"

#include "jampack/analysis/contacts.h"
#include "jampack/hard/lubachevsky_stillinger.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace jampack {
namespace {

constexpr double kR = 1e-4;  // [m]

void Record(const std::string& key, double value) {
  ::testing::Test::RecordProperty(key, std::to_string(value));
  std::printf("  %-34s %.10g\n", key.c_str(), value);
}

void RecordStage(const std::string& tag, const CompressionSummary& s, double estar) {
  std::printf("%s\n  %s\n", s.BriefReport().c_str(), s.message.c_str());
  Record(tag + "_p_over_estar", s.pressure / estar);
  Record(tag + "_phi", s.phi);
  Record(tag + "_nonrattlers", double(s.nonrattlers));
  Record(tag + "_contacts_nonrattler", double(s.contacts_nonrattler));
  Record(tag + "_isostatic_excess", double(s.isostatic_excess));
  Record(tag + "_z_nonrattler", s.z_nonrattler);
  Record(tag + "_rattler_fraction", s.rattler_fraction);
  Record(tag + "_residual", s.residual);
  Record(tag + "_minimizations", double(s.minimizations));
  Record(tag + "_iterations", double(s.iterations));
  Record(tag + "_hypostatic_stalls", double(s.hypostatic_stalls));
  Record(tag + "_wall_seconds", s.wall_seconds);
  for (const CompressionPoint& pt : s.history)
    std::printf("    phi %.12f  p/E* %.4e  residual %.2g  iterations %lld  %s\n", pt.phi,
                pt.pressure / estar, pt.residual, static_cast<long long>(pt.iterations),
                TerminationName(pt.termination));
}

TEST(IsostaticValidation, HertzPackingIsIsostaticAtJamming) {
  const auto t0 = std::chrono::steady_clock::now();
  State st = MakeRandomGas(std::vector<double>(1000, kR), 0.3, 31);
  HardSphereOptions hs;
  hs.growth_rate = 1e-2;
  hs.target_phi = 0.63;
  hs.jam_pressure = 0.0;
  hs.seed = 31;
  const HardSphereSummary h = RunHardSphere(hs, st);
  std::printf("%s\n", h.BriefReport().c_str());
  ASSERT_EQ(h.termination, Termination::kConverged) << h.message;
  ASSERT_GE(MinimumGap(st.packing).min_relative_gap, -1e-10);

  const ContactLaw law;  // Hertz, glass
  const double estar = EffectiveYoungModulus(law.material);
  ASSERT_NEAR(estar, 36.25e9, 1e3);

  // Stage 1: p/E* = 1e-7 (3.625 kPa).
  CompressToPressureOptions o;
  o.law = law;
  o.target_pressure = 1e-7 * estar;
  o.relative_tolerance = 1e-3;
  o.max_step = 3e-3;
  const CompressionSummary s1 = CompressToPressure(o, st);
  RecordStage("p1e-7", s1, estar);
  ASSERT_EQ(s1.termination, Termination::kConverged) << s1.message;
  EXPECT_LT(std::abs(s1.pressure / o.target_pressure - 1.0), 1e-3);
  EXPECT_LT(s1.residual, 1e-8);  // round-off floor here ~2e-10
  EXPECT_GE(s1.isostatic_excess, 0) << "hypostatic: not jammed";
  EXPECT_GE(s1.isostatic_excess, 5) << "fewer excess contacts than Z - 6 ~ p^(1/3) predicts";
  EXPECT_LE(s1.isostatic_excess, 60) << "more excess contacts than Z - 6 ~ p^(1/3) predicts";
  EXPECT_GT(s1.phi, 0.635);
  EXPECT_LT(s1.phi, 0.65);
  EXPECT_LT(s1.rattler_fraction, 0.05);

  // Stage 2: decompress to p/E* = 1e-12 (0.036 Pa): isostatic.
  o.target_pressure = 1e-12 * estar;
  o.relative_tolerance = 5e-2;
  const CompressionSummary s2 = CompressToPressure(o, st);
  RecordStage("p1e-12", s2, estar);
  // At p/E* ~ 1e-12 the minimised p(phi) of an N = 1000 packing can jump over the target
  // within a bracket of 1e-10 in phi (a rearrangement: measured with the lean force loop, p from
  // 0 to 1.65e-12 E* at phi = 0.643347), and the root finder then ends on its budget. The
  // physics asserted here is the isostaticity of the p -> 0 limit, so such an end counts when
  // the returned state is jammed at p/E* <= 1e-11 (predicted excess < 1 there).
  const bool jumped = s2.termination == Termination::kMinimizationBudget && s2.pressure > 0.0 &&
                      s2.pressure <= 1e-11 * estar && s2.message.find("between phi") != std::string::npos;
  ASSERT_TRUE(s2.termination == Termination::kConverged || jumped) << s2.message;
  if (!jumped) EXPECT_LT(std::abs(s2.pressure / o.target_pressure - 1.0), 5e-2);
  EXPECT_LT(s2.residual, 1e-4);  // round-off floor here ~1e-6: contact forces still resolved
  EXPECT_GE(s2.isostatic_excess, 0) << "hypostatic: not jammed";
  EXPECT_LE(s2.isostatic_excess, 2) << "N_c = " << s2.contacts_nonrattler << ", N' = " << s2.nonrattlers;
  EXPECT_LT(s2.isostatic_excess, s1.isostatic_excess);
  EXPECT_LT(s2.phi, s1.phi);
  EXPECT_LT(s1.phi - s2.phi, 2e-4);  // Delta phi ~ p^(2/3): both within ~1e-4 of phi_J
  ASSERT_EQ(st.contacts.size(), s2.contacts);

  // Excess at stage 1 against Z - Z_c = z_0 Delta phi^(1/2), z_0 = 7.7, Delta phi = phi1 - phi2.
  const double predicted = s1.nonrattlers * 7.7 * std::sqrt(s1.phi - s2.phi) / 2.0;
  Record("p1e-7_excess_predicted", predicted);
  EXPECT_GT(s1.isostatic_excess, predicted / 3.0);
  EXPECT_LT(s1.isostatic_excess, predicted * 3.0);

  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Record("total_wall_seconds", wall);
  EXPECT_LT(wall, 600.0) << "too slow for a validation test on this machine";
}

}  // namespace
}  // namespace jampack
