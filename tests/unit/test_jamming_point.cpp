// Jamming-point bisection oracles:
//  - a perfect FCC crystal jams exactly where its spheres touch, phi = pi / (3 sqrt 2): the
//    bisection from a compressed crystal brackets that value within the tolerance (1e-7 here);
//  - a random packing (N = 256, Lubachevsky-Stillinger start) gives a bracket no wider than the
//    tolerance, a returned packing that is jammed (p > 0) and at least isostatic among
//    non-rattlers (a rigid frictionless packing has N_c >= 3 (N' - 1) + 1), and the same phi_c
//    as a power-law fit of p(phi) over a sweep above it (two independent routes to phi_c);
//  - the sweep above phi_c then has the Hertz exponent beta = 3/2 with phi_c fixed;
//  - bad options throw Error with a message naming the problem.
#include "jampack/soft/jamming_point.h"

#include "jampack/core/error.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/soft/sweep.h"

#include "support/lattice.h"
#include "support/hard_sphere.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace jampack {
namespace {

const double kR = 1e-4;  // [m]

State Fcc(int cells, double R) { return testing_support::FccState(cells, testing_support::FccTouching(R), R); }

State LsJammed(std::size_t n, std::uint64_t seed) { return testing_support::LsJammed(n, seed, kR); }

// Counts the reporter's milestones (one per trial, with its verdict) and its status lines.
struct MilestoneCounter : Reporter {
  int milestones = 0, jammed = 0, status = 0;
  bool OnProgress(const Progress& p) override {
    if (!p.milestone) return ++status, true;
    ++milestones;
    if (p.stage == "jamming point" && p.line.find(": jammed") != std::string::npos) ++jammed;
    return true;
  }
};

TEST(JammingPoint, FccJamsWhereSpheresTouch) {
  State st = Fcc(3, kR);
  const double phi_touch = M_PI / (3.0 * std::sqrt(2.0));
  ScaleToPhi(st.packing, 0.745);
  JammingPointOptions o;
  o.phi_tolerance = 1e-7;
  MilestoneCounter rep;
  const JammingPointSummary s = LocateJammingPoint(o, st, &rep);
  // Every trial is one milestone (the log shows each), at least one jammed (phi_hi) and one not.
  EXPECT_EQ(rep.milestones, s.minimizations);
  EXPECT_GE(rep.jammed, 1);
  EXPECT_LT(rep.jammed, rep.milestones);
  std::printf("  %s\n", s.BriefReport().c_str());
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_LE(s.phi_lo, phi_touch);
  EXPECT_GE(s.phi_hi, phi_touch);
  EXPECT_LE(s.phi_hi - s.phi_lo, 1e-7);
  EXPECT_NEAR(s.phi_c, phi_touch, 0.5e-7);
  EXPECT_GT(s.pressure, 0.0);
  EXPECT_NEAR(st.packing.PackingFraction(), s.phi_hi, 1e-15);
  EXPECT_EQ(st.contacts.size(), 6u * st.packing.size());  // 12 neighbours each
}

// From any input: a dilute random gas (phi 0.3, no contact) and the same packing overcompressed
// to phi 0.70 are both bracketed within a small budget (the bracketing step doubles), and each
// ends just above a phi_c of random close packing with an isostatic network (excess 0..2).
TEST(JammingPoint, FromDiluteGasAndFromOvercompressed) {
  // The gas first; then its jammed packing overcompressed to 0.70.
  State st = MakeRandomGas(std::vector<double>(150, kR), 0.3, 11);
  for (int run = 0; run < 2; ++run) {
    if (run == 1) ScaleToPhi(st.packing, 0.70);
    const State start = st;
    JammingPointOptions o;
    o.max_minimizations = 40;
    const JammingPointSummary s = LocateJammingPoint(o, st);
    std::printf("  from phi %.2f: %s\n", start.packing.PackingFraction(), s.BriefReport().c_str());
    ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
    EXPECT_GT(s.phi_c, 0.60);
    EXPECT_LT(s.phi_c, 0.66);
    EXPECT_GE(s.isostatic_excess, 0);
    EXPECT_LE(s.isostatic_excess, 2);
  }
}

TEST(JammingPoint, RandomPackingBisectionAgreesWithPressureFit) {
  State st = LsJammed(256, 7);
  const double phi_ls = st.packing.PackingFraction();
  JammingPointOptions o;
  const JammingPointSummary s = LocateJammingPoint(o, st);
  std::printf("  LS phi %.6f\n  %s\n  %s\n", phi_ls, s.BriefReport().c_str(), s.message.c_str());
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_LE(s.phi_hi - s.phi_lo, o.phi_tolerance);
  EXPECT_GT(s.phi_c, 0.60);
  EXPECT_LT(s.phi_c, 0.67);
  EXPECT_GT(s.pressure, 0.0);
  EXPECT_GE(s.isostatic_excess, 0);  // rigid => at least isostatic
  EXPECT_EQ(s.termination, Termination::kConverged);

  SweepOptions so;
  so.delta_phi = LogSpaced(1e-5, 1e-2, 7);
  so.phi_c = s.phi_c;
  so.fit.bootstrap = 50;
  const SweepSummary w = RunSweep(so, st);
  std::printf("  %s\n  %s\n  %s\n  %s\n", w.message.c_str(), w.fit_message.c_str(),
              w.fit_fixed_message.c_str(), w.z_fit_message.c_str());
  for (const SweepRow& r : w.rows)
    std::printf("    phi - phi_c %.3e  p %.5g Pa  z' %.4f  excess %ld\n", r.phi - s.phi_c, r.pressure,
                r.z_nonrattler, r.isostatic_excess);
  ASSERT_EQ(w.termination, Termination::kConverged) << w.message;
  ASSERT_EQ(w.rows.size(), 7u);
  EXPECT_NEAR(w.rows.front().phi, s.phi_c + 1e-5, 1e-12);
  ASSERT_TRUE(w.fit_ok) << w.fit_message;
  ASSERT_TRUE(w.fit_fixed_ok) << w.fit_fixed_message;
  EXPECT_NEAR(w.fit.x_c, s.phi_c, 2e-5);
  EXPECT_NEAR(w.fit_fixed.b, 1.5, 0.1);
}

// A stall in the narrowing towards an isostatic phi_hi stops that narrowing and is left out of
// the bracket. Stalls are made likely here by a short stall clock (the minimiser gives up after
// 300 evaluations without progress), as they happen at N = 10^4 with the default one; with it
// even well jammed trials stall, so this phi_c is not a physical one, only the search's logic
// is under test.
TEST(JammingPoint, StallWhileNarrowingForIsostaticityStopsIt) {
  State st = LsJammed(256, 7);
  JammingPointOptions o;
  o.minimizer.stall_iterations = 300;
  o.max_isostatic_excess = 0;
  MilestoneCounter rep;
  const JammingPointSummary s = LocateJammingPoint(o, st, &rep);
  std::printf("  %s\n  %s\n", s.BriefReport().c_str(), s.message.c_str());
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  ASSERT_TRUE(s.isostatic_narrowing_stopped);
  EXPECT_GE(s.other_stalls, 1);
  EXPECT_NE(s.message.find("left out of the bracket"), std::string::npos) << s.message;
  // The bracket is still within the tolerance, phi_hi jammed and balanced, and phi_lo a trial
  // that unjammed: the returned packing taken to phi_lo by the default minimiser unjams there.
  EXPECT_LE(s.phi_hi - s.phi_lo, o.phi_tolerance);
  EXPECT_GT(s.pressure, 0.0);
  EXPECT_GE(s.isostatic_excess, 0);
  EXPECT_LT(s.residual, 1e-6);
  EXPECT_EQ(rep.milestones, s.minimizations);
  // The narrowing for isostaticity only narrows: the bracket lies within that of the same search
  // without it (max_isostatic_excess -1), which ends where the narrowing began.
  State st2 = LsJammed(256, 7);
  JammingPointOptions o2 = o;
  o2.max_isostatic_excess = -1;
  const JammingPointSummary s2 = LocateJammingPoint(o2, st2);
  std::printf("  without: %s\n", s2.BriefReport().c_str());
  ASSERT_EQ(s2.termination, Termination::kConverged) << s2.message;
  EXPECT_FALSE(s2.isostatic_narrowing_stopped);
  EXPECT_GE(s.phi_lo, s2.phi_lo);
  EXPECT_LE(s.phi_hi, s2.phi_hi);
  EXPECT_LT(s.phi_hi - s.phi_lo, s2.phi_hi - s2.phi_lo);
}

TEST(JammingPoint, BadOptionsThrowClearly) {
  State st = Fcc(2, kR);
  ScaleToPhi(st.packing, 0.75);
  auto expect_error = [&](JammingPointOptions o, const std::string& fragment) {
    std::string why;
    EXPECT_FALSE(o.IsValid(&why));
    EXPECT_NE(why.find(fragment), std::string::npos) << why;
    State copy = st;
    EXPECT_THROW(LocateJammingPoint(o, copy), Error);
  };
  JammingPointOptions o;
  o.phi_tolerance = 0.0;
  expect_error(o, "phi tolerance");
  o = JammingPointOptions();
  o.phi_tolerance = std::nan("");
  expect_error(o, "phi tolerance");
  o = JammingPointOptions();
  o.initial_step = 0.5;
  expect_error(o, "initial step");
  o = JammingPointOptions();
  o.max_minimizations = 0;
  expect_error(o, "max minimizations");
  o = JammingPointOptions();
  o.law.material.poisson = 0.7;
  expect_error(o, "jamming point");
  // A Hertz overlap beyond the law's validity is refused.
  State squashed = Fcc(2, kR);
  ScaleToPhi(squashed.packing, 0.9);
  EXPECT_THROW(LocateJammingPoint(JammingPointOptions(), squashed), Error);
}

}  // namespace
}  // namespace jampack
