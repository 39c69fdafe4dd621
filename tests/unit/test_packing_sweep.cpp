// The library's per-seed pipeline (pipeline/packing_sweep.h) against its parts run by hand on
// the same seed: the hard-sphere start, LocateJammingPoint and RunSweep give the same phi_c and
// the same rows bit for bit (a cross-check of two paths); every step the observer sees is the
// row's state (its pressure from ComputeEnergy equals the row's); the delta-phi ladder sits at
// phi_c + delta_phi exactly; the moduli of a compressed Hertz packing are positive and the
// rigidity onset is found; the JSON form holds the same numbers. The ensemble runner: the same
// results for 1 and 4 threads, reused seeds kept, a failing seed recorded without stopping the
// others; the ensemble statistics of hand-made per-seed results are their mean and standard
// error. The frictional ladder: every rung at its target pressure in force and torque balance,
// the moduli positive, and a ladder resumed from a kept rung's state gives the same later rungs
// bit for bit (what sweep --friction --resume relies on).
#include "jampack/pipeline/ensemble.h"
#include "jampack/pipeline/frictional_ladder.h"
#include "jampack/pipeline/packing_sweep.h"

#include "jampack/core/error.h"
#include "jampack/neighbor/verlet_list.h"
#include "jampack/soft/energy.h"

#include "support/bidisperse_gas.h"

#include <gtest/gtest.h>

#include <cmath>

namespace jampack {
namespace {

PackingSweepOptions SmallOptions() {
  PackingSweepOptions o;
  o.n = 64;
  o.sizes = SizeDistribution::Parse("mono", 1e-4);
  o.sweep.delta_phi = {1e-3, 1e-2, 5e-2};
  o.moduli = true;
  return o;
}

TEST(PackingSweep, EqualsItsPartsRunByHand) {
  const PackingSweepOptions o = SmallOptions();
  const std::uint64_t seed = 5;
  std::vector<double> seen_pressure;
  std::size_t hard_sphere_calls = 0, jammed_calls = 0;
  PackingSweepObserver obs;
  obs.on_hard_sphere = [&](const State&, const HardSphereSummary& hs) {
    ++hard_sphere_calls;
    EXPECT_EQ(hs.termination, Termination::kConverged);
  };
  obs.on_jamming_point = [&](const State& st, const JammingPointSummary& js, const JammingVerdict* v) {
    ++jammed_calls;
    ASSERT_NE(v, nullptr);
    EXPECT_TRUE(v->jammed) << v->line;
    EXPECT_EQ(st.packing.PackingFraction(), js.phi_hi);
  };
  obs.on_step = [&](std::size_t step, const State& st, const CompressionSummary& c, const ModuliSummary* m) {
    EXPECT_EQ(step, seen_pressure.size());
    VerletList list(0.0);
    list.Build(st.packing);
    const EnergyResult r = ComputeEnergy(st.packing, o.sweep.law, list, false);
    EXPECT_NEAR(r.pressure / c.pressure, 1.0, 1e-12);
    ASSERT_NE(m, nullptr);
    seen_pressure.push_back(c.pressure);
  };
  const PackingSweepSummary s = RunPackingSweep(o, seed, nullptr, obs);
  EXPECT_EQ(hard_sphere_calls, 1u);
  EXPECT_EQ(jammed_calls, 1u);
  ASSERT_EQ(s.sweep.termination, Termination::kConverged) << s.sweep.message;
  ASSERT_EQ(s.sweep.rows.size(), 3u);
  ASSERT_EQ(seen_pressure.size(), 3u);

  // The same pipeline by hand.
  State st = MakeRandomGas(o.sizes, o.n, o.initial_phi, seed);
  HardSphereOptions ho = o.hard_sphere;
  ho.seed = seed;
  RunHardSphere(ho, st);
  JammingPointOptions jo;
  jo.phi_tolerance = o.phi_tolerance;
  jo.law = o.sweep.law;
  jo.minimizer = o.sweep.minimizer;
  const JammingPointSummary js = LocateJammingPoint(jo, st);
  EXPECT_EQ(js.phi_c, s.PhiC());
  SweepOptions so = o.sweep;
  so.phi_c = js.phi_c;
  so.fit.seed = seed;
  const SweepSummary by_hand = RunSweep(so, st);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(by_hand.rows[k].pressure, s.sweep.rows[k].pressure);
    EXPECT_EQ(by_hand.rows[k].phi, s.sweep.rows[k].phi);
    EXPECT_EQ(s.sweep.rows[k].pressure, seen_pressure[k]);
    EXPECT_NEAR(s.sweep.rows[k].phi, js.phi_c + o.sweep.delta_phi[k], 1e-12);
  }
  EXPECT_EQ(by_hand.fit_fixed.b, s.Beta());

  // Moduli: positive bulk modulus at every step; G above round-off at the top of the ladder.
  ASSERT_EQ(s.moduli.size(), 3u);
  for (const ModuliSummary& m : s.moduli) EXPECT_GT(m.bulk, 0.0);
  EXPECT_TRUE(s.rigidity.found);
  EXPECT_GT(s.moduli.back().shear, 1e-8 * s.moduli.back().shear_affine);

  const nlohmann::json j = PackingSweepJson(s);
  EXPECT_EQ(j["rows"].size(), 3u);
  EXPECT_EQ(j["phi_c"].get<double>(), js.phi_c);
  EXPECT_EQ(j["rows"][2]["pressure"].get<double>(), s.sweep.rows[2].pressure);
  EXPECT_EQ(j["rigidity"]["onset_step"].get<std::size_t>(), s.rigidity.onset_step);
  EXPECT_EQ(j["jamming_point"]["jammed"], true);
  EXPECT_EQ(j["n"], 64);
}

TEST(PackingSweep, BadOptionsThrowBeforeAnyWork) {
  PackingSweepOptions o = SmallOptions();
  o.phi_tolerance = 0.5;
  EXPECT_THROW(RunPackingSweep(o, 1, nullptr), Error);
  o = SmallOptions();
  o.sweep.delta_phi = {1e-2, 1e-3};  // not increasing
  EXPECT_THROW(RunPackingSweep(o, 1, nullptr), Error);
  o = SmallOptions();
  o.n = 1;
  EXPECT_THROW(RunPackingSweep(o, 1, nullptr), Error);
}

TEST(Ensemble, RunSeedsIsThreadIndependentReusesAndRecordsFailures) {
  const std::vector<std::uint64_t> seeds = {3, 1, 4, 15, 9, 2, 6};
  auto reuse = [](std::uint64_t seed, nlohmann::json* r) {
    if (seed % 3 != 0) return false;
    *r = {{"kept", seed}};
    return true;
  };
  auto run = [](std::uint64_t seed) -> nlohmann::json {
    if (seed == 4) throw Error("seed 4 broke");
    return {{"square", seed * seed}};
  };
  const std::vector<SeedResult> one = RunSeeds(seeds, 1, reuse, run), four = RunSeeds(seeds, 4, reuse, run);
  ASSERT_EQ(one.size(), seeds.size());
  for (std::size_t k = 0; k < seeds.size(); ++k) {
    EXPECT_EQ(one[k].seed, seeds[k]);
    EXPECT_EQ(one[k].result, four[k].result);
    EXPECT_EQ(one[k].reused, seeds[k] % 3 == 0);
    EXPECT_EQ(one[k].error, seeds[k] == 4 ? "seed 4 broke" : "");
    if (!one[k].reused && seeds[k] != 4) EXPECT_EQ(one[k].result["square"], seeds[k] * seeds[k]);
  }
}

TEST(Ensemble, SweepStatisticsAreTheMeanAndStandardError) {
  auto result = [](double phi_c, double beta, bool free_ok) {
    nlohmann::json j = {{"phi_c", phi_c}, {"beta", beta}, {"beta_error", 0.01}, {"theta", 0.5}, {"theta_error", 0.1}};
    j["fit_p_free"] = free_ok ? nlohmann::json{{"ok", true}, {"phi_c", phi_c - 1e-5}, {"exponent", beta + 0.02}}
                              : nlohmann::json{{"ok", false}, {"message", "too few points"}};
    return j;
  };
  std::vector<SeedResult> r(4);
  r[0] = {1, result(0.640, 1.50, true), false, ""};
  r[1] = {2, result(0.642, 1.54, true), true, ""};
  r[2] = {3, result(0.644, 1.46, false), false, ""};
  r[3] = {4, nullptr, false, "the jamming point was not located"};
  const SweepEnsembleSummary s = SummarizeSweepEnsemble(r);
  EXPECT_EQ(s.failed, 1u);
  EXPECT_EQ(s.phi_c.n, 3u);
  EXPECT_NEAR(s.phi_c.mean, 0.642, 1e-15);
  EXPECT_NEAR(s.phi_c.std, 0.002, 1e-15);                   // sample std of 0.640, 0.642, 0.644
  EXPECT_NEAR(s.phi_c.std_error, 0.002 / std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(s.beta.mean, 1.50, 1e-15);
  EXPECT_EQ(s.beta_free.n, 2u);  // seed 3's free fit failed: left out
  EXPECT_NEAR(s.beta_free.mean, 1.54, 1e-14);
  const nlohmann::json j = SweepEnsembleJson(s);
  EXPECT_EQ(j["failed"], 1);
  EXPECT_EQ(j["per_seed"][3]["error"], "the jamming point was not located");
  EXPECT_EQ(j["per_seed"][2]["phi_c_free"].dump(), "null");  // NaN, written as null
  EXPECT_EQ(j["seeds"], nlohmann::json({1, 2, 3, 4}));
  EXPECT_NEAR(j["phi_c"]["mean"].get<double>(), 0.642, 1e-15);
}

TEST(FrictionalLadder, RungsReachTheirTargetsAndResumeBitForBit) {
  MinimizerSummary relax;
  State gas = testing_support::BidisperseGas(7, 80, 1e-4, &relax);
  FrictionalLadderOptions o;
  o.stage.material.friction = 0.3;
  o.stage.force_tolerance = 1e-10;
  o.target_pressures = {1e4, 3e4, 1e5};
  o.max_step = 0.01;
  o.moduli = true;
  State full = gas;
  std::vector<State> states;
  const std::vector<FrictionalRung> rungs =
      RunFrictionalLadder(o, full, 0, [&](const FrictionalRung&, const State& st) { states.push_back(st); });
  ASSERT_EQ(rungs.size(), 3u);
  for (const FrictionalRung& r : rungs) {
    ASSERT_TRUE(r.Reached()) << r.stage.message;
    EXPECT_NEAR(r.stage.report.pressure / r.target_pressure, 1.0, 1e-6);
    EXPECT_LT(r.stage.report.residual_force, 1e-9);
    EXPECT_LT(r.stage.report.residual_torque, 1e-9);
    EXPECT_LE(r.stage.report.max_mobilisation, 1.0 + 1e-12);  // Coulomb
    ASSERT_TRUE(r.has_moduli);
    EXPECT_GT(r.moduli.bulk, 0.0);
    EXPECT_EQ(FrictionalRungRow(r).size(), kFrictionalRungColumns.size());
    EXPECT_EQ(FrictionalModuliRow(r).size(), kFrictionalModuliColumns.size());
    const nlohmann::json j = FrictionalRungJson(r);
    EXPECT_EQ(j["target_pressure_pa"].get<double>(), r.target_pressure);
    EXPECT_TRUE(j.contains("verdict") && j.contains("moduli"));
  }
  // Resume from rung 0's state: rungs 1 and 2 again, the same bits.
  State resumed = states[0];
  const std::vector<FrictionalRung> again = RunFrictionalLadder(o, resumed, 1);
  ASSERT_EQ(again.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(again[k].step, k + 1);
    EXPECT_EQ(again[k].stage.report.pressure, rungs[k + 1].stage.report.pressure);
    EXPECT_EQ(again[k].moduli.shear, rungs[k + 1].moduli.shear);
  }
  ASSERT_EQ(resumed.packing.position.size(), full.packing.position.size());
  for (std::size_t i = 0; i < full.packing.size(); ++i) EXPECT_EQ(resumed.packing.position[i], full.packing.position[i]);
  o.target_pressures = {1e5, 1e4};  // not increasing
  EXPECT_THROW(RunFrictionalLadder(o, resumed), Error);
}

}  // namespace
}  // namespace jampack
