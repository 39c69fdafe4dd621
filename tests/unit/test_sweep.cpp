// Compression sweep oracles:
//  - an FCC crystal (Hertz, 108 spheres, touching at the start) swept over 5 log-spaced pressure
//    targets: every row hits its target to 1e-6 relative, p and phi increase, the callback sees
//    every step, and the exponent of p vs (phi - phi_0) with phi_0 = pi/(3 sqrt 2) fixed is
//    1.5 +- 0.01 (affine FCC: p ~ eps^(3/2), phi - phi_0 ~ 3 phi_0 eps at small strain eps);
//  - the CSV has the comment, units and column lines and one line per step;
//  - a delta-phi ladder reaches phi_0 + delta_phi exactly;
//  - bad ladders throw Error;
//  - a step that leaves the compression branch with L-BFGS (harmonic N = 100, seed 6: the
//    packing unjams under compression) is redone with FIRE, which keeps p increasing.
#include "jampack/soft/sweep.h"

#include "jampack/analysis/power_law.h"
#include "jampack/core/error.h"
#include "jampack/core/size_distribution.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/soft/jamming_point.h"

#include "support/lattice.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace jampack {
namespace {

const double kR = 1e-4;  // [m]
const double kPhi0 = M_PI / (3.0 * std::sqrt(2.0));

// FCC with lattice constant a (touching at a = 2 sqrt 2 R), as in test_protocols.cpp.
State Fcc(int cells, double R) { return testing_support::FccState(cells, testing_support::FccTouching(R), R); }

std::vector<std::string> ReadLines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  return lines;
}

TEST(Sweep, FccPressureLadderHertzExponent) {
  State st = Fcc(3, kR);
  ASSERT_EQ(st.packing.size(), 108u);
  ASSERT_NEAR(st.packing.PackingFraction(), kPhi0, 1e-14);
  SweepOptions o;
  o.target_pressures = LogSpaced(1e3, 1e6, 5);  // p/E* ~ 3e-8 .. 3e-5
  std::vector<double> seen_phi;
  const SweepSummary s = RunSweep(o, st, [&](const State& state, const CompressionSummary& c) {
    EXPECT_EQ(c.termination, Termination::kConverged) << c.message;
    EXPECT_EQ(state.contacts.size(), c.contacts);
    seen_phi.push_back(state.packing.PackingFraction());
  });
  std::printf("  %s (%.2f s)\n  %s\n", s.message.c_str(), s.wall_seconds, s.fit_message.c_str());
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_TRUE(s.pressure_ladder);
  ASSERT_EQ(s.rows.size(), 5u);
  ASSERT_EQ(seen_phi.size(), 5u);
  std::vector<double> phi, p;
  for (std::size_t k = 0; k < s.rows.size(); ++k) {
    const SweepRow& r = s.rows[k];
    std::printf("    step %d  target %.6g  phi %.12f  p %.12g  sxx %.6g  z %.3f  E %.4g  "
                "res %.2g\n",
                r.step, r.target, r.phi, r.pressure, r.sigma_xx, r.z_mean, r.energy, r.residual);
    EXPECT_EQ(r.step, static_cast<int>(k));
    EXPECT_EQ(r.target, o.target_pressures[k]);
    EXPECT_LE(std::abs(r.pressure / r.target - 1.0), 1e-6);
    EXPECT_NEAR(r.phi, seen_phi[k], 1e-15);
    EXPECT_NEAR(r.sigma_xx / r.pressure, 1.0, 1e-9);  // isotropic
    EXPECT_NEAR(r.sigma_yy / r.pressure, 1.0, 1e-9);
    EXPECT_NEAR(r.sigma_zz / r.pressure, 1.0, 1e-9);
    EXPECT_NEAR((r.sigma_xx + r.sigma_yy + r.sigma_zz) / 3.0, r.pressure, 1e-9 * r.pressure);
    EXPECT_DOUBLE_EQ(r.z_mean, 12.0);
    EXPECT_GT(r.energy, 0.0);
    if (k > 0) {
      EXPECT_GT(r.pressure, s.rows[k - 1].pressure);
      EXPECT_GT(r.phi, s.rows[k - 1].phi);
      EXPECT_GT(r.energy, s.rows[k - 1].energy);
    }
    phi.push_back(r.phi);
    p.push_back(r.pressure);
  }
  const PowerLawFit fixed = FitPowerLawFixedXc(phi, p, kPhi0);
  std::printf("  fixed phi_c = %.10f: beta %.6f +- %.2g, A %.6g Pa\n", kPhi0, fixed.b,
              fixed.b_error, fixed.A);
  EXPECT_NEAR(fixed.b, 1.5, 0.01);
  // The summary's fit (phi_c free) finds the touching packing fraction and the Hertz exponent.
  ASSERT_TRUE(s.fit_ok) << s.fit_message;
  EXPECT_FALSE(s.fit.x_c_fixed);
  EXPECT_NEAR(s.fit.b, 1.5, 0.05);
  EXPECT_NEAR(s.fit.x_c, kPhi0, 1e-3);
  EXPECT_LT(s.fit.x_c, phi.front());

  // CSV: comment lines, units line, column names, one line per step.
  char dir_template[] = "/tmp/jampack_sweep_XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::string path = std::string(dir_template) + "/sweep.csv";
  WriteSweepCsv(s.rows, path, "FCC Hertz sweep\nN = 108");
  const std::vector<std::string> lines = ReadLines(path);
  ASSERT_EQ(lines.size(), 4u + 5u);
  EXPECT_EQ(lines[0], "# FCC Hertz sweep");
  EXPECT_EQ(lines[1], "# N = 108");
  EXPECT_EQ(lines[2].rfind("# units:", 0), 0u);
  EXPECT_NE(lines[2].find("phi [-]"), std::string::npos);
  EXPECT_NE(lines[2].find("p [Pa]"), std::string::npos);
  EXPECT_NE(lines[2].find("sigma_xx [Pa]"), std::string::npos);
  EXPECT_NE(lines[2].find("energy [J]"), std::string::npos);
  EXPECT_EQ(lines[3],
            "step,target,phi,p,sigma_xx,sigma_yy,sigma_zz,z_mean,z_nonrattler,rattler_fraction,"
            "energy,residual,isostatic_excess,nonrattlers");
  for (std::size_t k = 0; k < 5; ++k) {
    std::istringstream in(lines[4 + k]);
    std::vector<double> v;
    std::string cell;
    while (std::getline(in, cell, ',')) v.push_back(std::strtod(cell.c_str(), nullptr));
    ASSERT_EQ(v.size(), 14u) << lines[4 + k];
    EXPECT_EQ(v[0], static_cast<double>(k));
    EXPECT_EQ(v[2], s.rows[k].phi);       // 17 significant digits round-trip
    EXPECT_EQ(v[3], s.rows[k].pressure);
    EXPECT_EQ(v[10], s.rows[k].energy);
  }
  std::remove(path.c_str());
  rmdir(dir_template);
}

TEST(Sweep, DeltaPhiLadder) {
  State st = Fcc(3, kR);
  SweepOptions o;
  o.delta_phi = LogSpaced(1e-4, 1e-3, 3);
  int calls = 0;
  const SweepSummary s =
      RunSweep(o, st, [&](const State&, const CompressionSummary&) { ++calls; });
  std::printf("  %s\n  %s\n", s.message.c_str(), s.fit_message.c_str());
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_FALSE(s.pressure_ladder);
  EXPECT_EQ(calls, 3);
  ASSERT_EQ(s.rows.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(s.rows[k].phi, kPhi0 + o.delta_phi[k], 1e-14);
    EXPECT_NEAR(s.rows[k].target, kPhi0 + o.delta_phi[k], 1e-15);
    EXPECT_GT(s.rows[k].pressure, 0.0);
    if (k > 0) EXPECT_GT(s.rows[k].pressure, s.rows[k - 1].pressure);
  }
  EXPECT_TRUE(s.fit_ok) << s.fit_message;
}

// A sweep may compress beyond the Hertz validity bound delta/R = 0.1 on its own (reported, not
// refused): FCC at phi_0 + 0.13 has delta/R = 2 (1 - (phi_0/phi)^(1/3)) = 0.105, and the next
// step starts from there. With phi_c given, the ladder is above phi_c, not the start.
TEST(Sweep, PassesTheHertzOverlapBoundAndUsesPhiC) {
  State st = Fcc(2, kR);
  SweepOptions o;
  o.delta_phi = {0.13, 0.15};
  o.phi_c = kPhi0 - 1e-3;  // any reference below the start
  o.max_step = 0.05;
  const SweepSummary s = RunSweep(o, st);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  ASSERT_EQ(s.rows.size(), 2u);
  EXPECT_NEAR(s.rows[0].phi, o.phi_c + 0.13, 1e-14);
  EXPECT_NEAR(s.rows[1].phi, o.phi_c + 0.15, 1e-14);
  // The first step's input is checked as usual.
  State squashed = Fcc(2, kR);
  ScaleToPhi(squashed.packing, 0.89);
  SweepOptions o2;
  o2.delta_phi = {0.001};
  EXPECT_THROW(RunSweep(o2, squashed), Error);
}

// The fits use the rows before the first stress drop (or phi not increasing).
TEST(Sweep, ContinuousBranchEndsAtTheFirstStressDrop) {
  auto rows = [](std::vector<std::pair<double, double>> v) {
    std::vector<SweepRow> r(v.size());
    for (std::size_t k = 0; k < v.size(); ++k) {
      r[k].phi = v[k].first;
      r[k].pressure = v[k].second;
    }
    return r;
  };
  std::size_t drops = 99;
  EXPECT_EQ(ContinuousBranch(rows({{0.64, 1}, {0.65, 2}, {0.66, 3}}), &drops), 3u);
  EXPECT_EQ(drops, 0u);
  EXPECT_EQ(ContinuousBranch(rows({{0.64, 1}, {0.65, 2}, {0.66, 1.5}, {0.67, 4}, {0.68, 0}}), &drops), 2u);
  EXPECT_EQ(drops, 2u);
  EXPECT_EQ(ContinuousBranch(rows({{0.64, 1}, {0.64, 2}}), &drops), 1u);  // phi did not increase
  EXPECT_EQ(ContinuousBranch({}, &drops), 0u);
}

// The sweep CLI's per-seed start (generate --rate 0.03 --seed 6 --n 100, then the bisection),
// harmonic law with epsilon 1e-6 J.
TEST(Sweep, AStepThatLeavesTheBranchIsRedoneWithFire) {
  const std::uint64_t seed = 6;
  State start = MakeRandomGas(SizeDistribution::Parse("mono", kR), 100, 0.2, seed);
  HardSphereOptions ho;
  ho.growth_rate = 0.03;
  ho.seed = seed;
  ASSERT_EQ(RunHardSphere(ho, start).termination, Termination::kConverged);
  ContactLaw law;
  law.kind = ContactLaw::kHarmonic;
  law.epsilon = 1e-6;
  JammingPointOptions jo;
  jo.law = law;
  const JammingPointSummary js = LocateJammingPoint(jo, start);
  ASSERT_EQ(js.termination, Termination::kConverged) << js.message;

  SweepOptions o;
  o.law = law;
  o.delta_phi = LogSpaced(1e-5, 1e-2, 13);
  o.max_step = 0.05;
  o.phi_c = js.phi_c;
  o.fit.bootstrap = 0;
  o.retry_drops_with_fire = false;
  State a = start;
  const SweepSummary without = RunSweep(o, a);
  ASSERT_EQ(without.termination, Termination::kConverged) << without.message;
  // The case this test is about: L-BFGS alone leaves the branch somewhere on this ladder.
  ASSERT_LT(without.branch_rows, without.rows.size());

  o.retry_drops_with_fire = true;
  State b = start;
  const SweepSummary with = RunSweep(o, b);
  ASSERT_EQ(with.termination, Termination::kConverged) << with.message;
  EXPECT_GE(with.fire_retries, 1u);
  EXPECT_EQ(with.stress_drops, 0u);
  EXPECT_EQ(with.branch_rows, with.rows.size());  // p and phi increase on every step
  std::size_t flagged = 0;
  for (std::size_t k = 0; k < with.rows.size(); ++k) {
    flagged += with.rows[k].fire_retry;
    if (k > 0) EXPECT_GT(with.rows[k].pressure, with.rows[k - 1].pressure) << "step " << k;
    // Every row is a converged, jammed minimum at its target.
    EXPECT_NEAR(with.rows[k].phi, js.phi_c + o.delta_phi[k], 1e-12);
    EXPECT_LT(with.rows[k].residual, 1e-6);
  }
  EXPECT_EQ(flagged, with.fire_retries);
  // The steps before the first drop are the same computation with and without the retry.
  for (std::size_t k = 0; k < without.branch_rows; ++k)
    EXPECT_EQ(with.rows[k].pressure, without.rows[k].pressure) << "step " << k;
}

TEST(Sweep, LogSpaced) {
  const std::vector<double> v = LogSpaced(1.0, 1000.0, 4);
  ASSERT_EQ(v.size(), 4u);
  EXPECT_EQ(v[0], 1.0);
  EXPECT_NEAR(v[1], 10.0, 1e-12);
  EXPECT_NEAR(v[2], 100.0, 1e-10);
  EXPECT_EQ(v[3], 1000.0);
  EXPECT_THROW(LogSpaced(0.0, 1.0, 3), Error);
  EXPECT_THROW(LogSpaced(2.0, 1.0, 3), Error);
  EXPECT_THROW(LogSpaced(1.0, 2.0, 1), Error);
}

TEST(Sweep, BadLadderThrows) {
  SweepOptions o;
  State st = Fcc(2, kR);
  EXPECT_THROW(RunSweep(o, st), Error);  // empty
  o.target_pressures = {1e3, 1e4};
  o.delta_phi = {1e-3};
  EXPECT_THROW(RunSweep(o, st), Error);  // both
  o.delta_phi.clear();
  o.target_pressures = {1e4, 1e3};
  try {
    RunSweep(o, st);
    ADD_FAILURE() << "decreasing ladder accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("strictly increasing"), std::string::npos) << e.what();
  }
  o.target_pressures = {1e3, -1.0};
  EXPECT_THROW(RunSweep(o, st), Error);
  o.target_pressures = {1e3, std::nan("")};
  EXPECT_THROW(RunSweep(o, st), Error);
  o.target_pressures = {1e3};
  o.max_step = 0.0;
  EXPECT_THROW(RunSweep(o, st), Error);
}

}  // namespace
}  // namespace jampack
