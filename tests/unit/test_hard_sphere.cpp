// System-level invariants of the Lubachevsky-Stillinger stage (hard/lubachevsky_stillinger.h):
// no overlaps, momentum and energy conservation at zero growth, reproducibility, exact target
// phi, option validation and input errors, the random-gas initial condition, and checkpoints:
// taking them changes nothing, and a run resumed from one ends in the same bits.
#include "jampack/hard/lubachevsky_stillinger.h"

#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/core/reporter.h"
#include "jampack/core/size_distribution.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace jampack {
namespace {

constexpr double kR = 1e-4;  // [m]

State MonoGas(std::size_t n, double phi, std::uint64_t seed) {
  return MakeRandomGas(std::vector<double>(n, kR), phi, seed);
}

std::vector<double> Bidisperse(std::size_t n, double ratio, std::uint64_t seed) {
  SizeDistribution d;
  d.kind = SizeDistribution::Kind::kBidisperse;
  d.radius = kR;
  d.large_fraction = 0.5;
  d.size_ratio = ratio;
  Rng rng(seed);
  return d.Sample(n, rng);
}

HardSphereOptions GrowTo(double target, double rate, std::uint64_t seed = 1) {
  HardSphereOptions o;
  o.growth_rate = rate;
  o.target_phi = target;
  o.jam_pressure = 0.0;
  o.seed = seed;
  return o;
}

double RelDiff(double a, double b) { return std::abs(a - b) / std::abs(b); }

// (b) 2000 spheres grown from 0.2 to 0.60, then 1e6 events of equilibrium dynamics: never an
// overlap, momentum stays zero, and at zero growth the energy is conserved without rescaling.
TEST(HardSphere, NoOverlapsAndConservationLaws) {
  State st = MonoGas(2000, 0.2, 11);
  const HardSphereSummary grow = RunHardSphere(GrowTo(0.60, 1e-2, 3), st);
  std::printf("grow:  %s\n", grow.BriefReport().c_str());
  EXPECT_EQ(grow.termination, Termination::kConverged) << grow.message;
  EXPECT_GE(MinimumGap(st.packing).min_relative_gap, -1e-10);
  EXPECT_GE(grow.min_relative_gap, -1e-10);
  EXPECT_LT(grow.max_momentum_per_particle, 1e-12);
  EXPECT_GT(grow.collisions, 0);
  EXPECT_GT(grow.rescales, 0);  // growth pumps energy in: the thermostat must have acted

  HardSphereOptions eq;
  eq.growth_rate = 0.0;
  eq.target_phi = 0.0;
  eq.max_events = 1000000;
  eq.seed = 4;
  const double phi_before = st.packing.PackingFraction();
  const HardSphereSummary run = RunHardSphere(eq, st);
  std::printf("equil: %s\n", run.BriefReport().c_str());
  EXPECT_EQ(run.termination, Termination::kEventBudget) << run.message;
  EXPECT_EQ(run.events, 1000000);
  EXPECT_GE(MinimumGap(st.packing).min_relative_gap, -1e-10);
  EXPECT_LT(run.max_momentum_per_particle, 1e-12);
  EXPECT_LT(std::abs(run.kinetic_energy_drift), 1e-10);
  EXPECT_EQ(run.rescales, 0);
  EXPECT_EQ(run.grid_rebuilds, 0);
  // Zero growth: the packing fraction does not move.
  EXPECT_LT(RelDiff(run.phi, phi_before), 1e-12);
  EXPECT_LT(RelDiff(run.phi_initial, phi_before), 1e-12);
  EXPECT_LT(RelDiff(st.packing.PackingFraction(), phi_before), 1e-12);
  // Dense liquid, just compressed and not yet relaxed: Z well above the ideal gas (the
  // equilibrium Carnahan-Starling value at 0.60 is 27; a fresh fast compression sits higher).
  // A loose sanity bound only; the equation of state is checked in the validation test.
  EXPECT_GT(run.reduced_pressure_run, 15.0);
  EXPECT_LT(run.reduced_pressure_run, 60.0);
}

// (c) Reproducibility.
TEST(HardSphere, SameSeedBitIdenticalDifferentSeedDifferent) {
  const State gas = MonoGas(500, 0.2, 5);
  {
    const State gas2 = MonoGas(500, 0.2, 5);
    ASSERT_EQ(gas.packing.position, gas2.packing.position);
    const State gas3 = MonoGas(500, 0.2, 6);
    EXPECT_NE(gas.packing.position, gas3.packing.position);
  }
  State a = gas, b = gas, c = gas;
  const HardSphereSummary sa = RunHardSphere(GrowTo(0.5, 0.05, 9), a);
  const HardSphereSummary sb = RunHardSphere(GrowTo(0.5, 0.05, 9), b);
  const HardSphereSummary sc = RunHardSphere(GrowTo(0.5, 0.05, 10), c);
  ASSERT_EQ(sa.termination, Termination::kConverged);
  ASSERT_EQ(sc.termination, Termination::kConverged);
  EXPECT_EQ(sa.events, sb.events);
  EXPECT_EQ(sa.collisions, sb.collisions);
  EXPECT_EQ(a.packing.box.h(), b.packing.box.h());
  ASSERT_EQ(a.packing.position.size(), b.packing.position.size());
  for (std::size_t i = 0; i < a.packing.position.size(); ++i)
    ASSERT_EQ(a.packing.position[i], b.packing.position[i]) << "particle " << i;
  EXPECT_NE(a.packing.position, c.packing.position);
  EXPECT_NE(sa.events, sc.events);
}

// (d) The target phi is hit exactly and the output state agrees with the summary.
TEST(HardSphere, ReachesTargetPhiExactly) {
  for (int bi = 0; bi < 2; ++bi) {
    const std::vector<double> radii = bi ? Bidisperse(600, 1.4, 2) : std::vector<double>(600, kR);
    State st = MakeRandomGas(radii, 0.25, 8);
    const double target = bi ? 0.58 : 0.55;
    const HardSphereSummary s = RunHardSphere(GrowTo(target, 0.05, 1), st);
    SCOPED_TRACE(bi ? "bidisperse" : "monodisperse");
    EXPECT_EQ(s.termination, Termination::kConverged) << s.message;
    EXPECT_LT(std::abs(s.phi - target), 1e-12);
    EXPECT_LT(RelDiff(s.phi_initial, 0.25), 1e-12);
    EXPECT_LT(RelDiff(st.packing.PackingFraction(), s.phi), 1e-12);
    ASSERT_EQ(st.packing.radius.size(), radii.size());
    for (std::size_t i = 0; i < radii.size(); ++i) ASSERT_EQ(st.packing.radius[i], radii[i]) << i;
    EXPECT_GE(MinimumGap(st.packing).min_relative_gap, -1e-10);
    std::string why;
    EXPECT_TRUE(st.IsValid(&why)) << why;
    // Positions in the primary cell.
    const Vec3 L = st.packing.box.Lengths();
    for (const Vec3& x : st.packing.position)
      for (int k = 0; k < 3; ++k) {
        ASSERT_GE(x[k], 0.0);
        ASSERT_LT(x[k], L[k]);
      }
  }
}

// An already-dense input asked for a lower target converges at once, untouched.
TEST(HardSphere, TargetBelowInputIsImmediate) {
  State st = MonoGas(300, 0.3, 1);
  const HardSphereSummary s = RunHardSphere(GrowTo(0.2, 0.01), st);
  EXPECT_EQ(s.termination, Termination::kConverged);
  EXPECT_EQ(s.events, 0);
  EXPECT_LT(RelDiff(st.packing.PackingFraction(), 0.3), 1e-12);
}

// Budgets stop exactly; a reporter can stop the run.
TEST(HardSphere, BudgetsAndReporter) {
  State st = MonoGas(400, 0.3, 2);
  HardSphereOptions o;
  o.growth_rate = 0.0;
  o.max_events = 12345;
  const HardSphereSummary s = RunHardSphere(o, st);
  EXPECT_EQ(s.termination, Termination::kEventBudget);
  EXPECT_EQ(s.events, 12345);
  EXPECT_EQ(s.events, s.collisions + s.list_rebuilds);

  struct Stopper : Reporter {
    int calls = 0;
    bool OnProgress(const Progress& p) override {
      ++calls;
      EXPECT_EQ(p.stage, "hard-sphere");
      return false;
    }
  } stopper;
  State st2 = MonoGas(400, 0.2, 2);
  const HardSphereSummary s2 = RunHardSphere(GrowTo(0.6, 0.01), st2, &stopper);
  EXPECT_EQ(s2.termination, Termination::kUserStopped);
  EXPECT_EQ(stopper.calls, 1);
  EXPECT_LT(s2.phi, 0.6);
  EXPECT_GE(MinimumGap(st2.packing).min_relative_gap, -1e-10);
  EXPECT_LT(RelDiff(st2.packing.PackingFraction(), s2.phi), 1e-12);

  HardSphereOptions ot;
  ot.growth_rate = 0.0;
  ot.max_time = 2.5;
  State st3 = MonoGas(400, 0.3, 3);
  const HardSphereSummary s3 = RunHardSphere(ot, st3);
  EXPECT_EQ(s3.termination, Termination::kTimeBudget);
  EXPECT_LT(RelDiff(s3.reduced_time, 2.5), 1e-12);
}

// The state a run returns must be accepted as the input of the next run (this is how
// `generate --from` continues a packing). A run stopped by an event budget or by the jamming
// pressure ends exactly at a collision, with that pair at contact to round-off; the output must
// still not count as "overlapping" for the next run.
TEST(HardSphere, OutputIsAcceptedAsInput) {
  const State gas = MonoGas(300, 0.3, 1);
  int rejected = 0;
  std::string first;
  for (int budget = 1; budget <= 40; ++budget) {
    State st = gas;
    HardSphereOptions o;
    o.growth_rate = 0.0;
    o.max_events = budget;
    RunHardSphere(o, st);
    EXPECT_GE(MinimumGap(st.packing).min_relative_gap, -1e-10);
    HardSphereOptions next = o;
    next.max_events = 10;
    try {
      RunHardSphere(next, st);
    } catch (const Error& e) {
      if (rejected++ == 0) first = "max_events " + std::to_string(budget) + ": " + e.what();
    }
  }
  EXPECT_EQ(rejected, 0) << rejected << " of 40 outputs rejected as input; first: " << first;
}

// (e) Option validation and input errors.
TEST(HardSphere, OptionsValidation) {
  std::string why;
  HardSphereOptions ok;
  EXPECT_TRUE(ok.IsValid(&why)) << why;

  HardSphereOptions o = ok;
  o.growth_rate = -1e-3;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("growth"), std::string::npos) << why;

  o = ok;
  o.target_phi = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  o.target_phi = 1.5;
  EXPECT_FALSE(o.IsValid(&why));
  o.target_phi = -0.1;
  EXPECT_FALSE(o.IsValid(&why));
  o.target_phi = std::nan("");
  EXPECT_FALSE(o.IsValid(&why));

  o = ok;
  o.growth_rate = 0.0;  // jam_pressure alone can never be reached at zero growth
  EXPECT_FALSE(o.IsValid(&why));
  o.target_phi = 0.5;
  EXPECT_FALSE(o.IsValid(&why));
  o.max_events = 1000;
  EXPECT_TRUE(o.IsValid(&why)) << why;

  o = ok;
  o.target_phi = 0.0;
  o.jam_pressure = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("stop"), std::string::npos) << why;

  o = ok;
  o.max_events = -1;
  EXPECT_FALSE(o.IsValid(&why));

  // RunHardSphere refuses invalid options.
  State st = MonoGas(100, 0.2, 1);
  HardSphereOptions bad = ok;
  bad.growth_rate = -1.0;
  EXPECT_THROW(RunHardSphere(bad, st), Error);
}

TEST(HardSphere, RejectsOverlappingInputNamingThePair) {
  // Eight spheres on a 2x2x2 grid of spacing 10 R, then sphere 6 moved to 1.9 R from sphere 3:
  // the only overlap is the pair (3, 6).
  State st;
  st.packing.box = Box::Cubic(20 * kR);
  for (int i = 0; i < 8; ++i) {
    st.packing.radius.push_back(kR);
    st.packing.position.push_back(Vec3(5 + 10 * (i & 1), 5 + 10 * ((i >> 1) & 1), 5 + 10 * (i >> 2)) * kR);
  }
  st.packing.position[6] = st.packing.position[3] + Vec3(0, 1.9 * kR, 0);
  const GapReport g = MinimumGap(st.packing);
  ASSERT_EQ(g.i, 3u);
  ASSERT_EQ(g.j, 6u);
  ASSERT_NEAR(g.min_relative_gap, -0.05, 1e-12);
  try {
    RunHardSphere(GrowTo(0.3, 0.01), st);
    FAIL() << "no exception for overlapping input";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("overlap"), std::string::npos) << m;
    EXPECT_NE(m.find("particles 3 and 6"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << "multi-line message: " << m;
  }
  // Moved apart to exactly 2 R + a hair: accepted.
  st.packing.position[6] = st.packing.position[3] + Vec3(0, 2.0 * kR * (1 + 1e-12), 0);
  ASSERT_GE(MinimumGap(st.packing).min_relative_gap, 0.0);
  HardSphereOptions o;
  o.growth_rate = 0.0;
  o.max_events = 100;
  EXPECT_NO_THROW(RunHardSphere(o, st));
}

TEST(HardSphere, RejectsImpossibleTargetAndTooFewParticles) {
  State st = MonoGas(100, 0.2, 1);
  const std::vector<Vec3> before = st.packing.position;
  EXPECT_THROW(RunHardSphere(GrowTo(0.75, 0.01), st), Error);
  EXPECT_EQ(st.packing.position, before);  // untouched on error
  // Just above the FCC density pi/sqrt(18) = 0.74048 is impossible too.
  EXPECT_THROW(RunHardSphere(GrowTo(0.7405, 0.01), st), Error);

  State one = MonoGas(1, 0.1, 1);
  ASSERT_EQ(one.packing.size(), 1u);
  EXPECT_THROW(RunHardSphere(GrowTo(0.3, 0.01), one), Error);

  State empty;
  EXPECT_THROW(RunHardSphere(GrowTo(0.3, 0.01), empty), Error);
}

// Brute force over all pairs (independent of the cell lists): the smallest r_ij / (R_i + R_j) - 1.
double WorstRelativeGap(const Packing& p) {
  double worst = 1e300;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double d = p.box.MinimumImage(p.position[j] - p.position[i]).norm();
      worst = std::min(worst, d / (p.radius[i] + p.radius[j]) - 1.0);
    }
  return worst;
}

// Boxes under 3 cells wide use one cell and the minimum image. That is right while every pair
// that can collide before a list rebuild is closer than L/2, i.e. (1 + 2 shell) a_max s < L/2;
// the engine used to require L > 4 bounding diameters instead, so every mono run with N <= 62
// (generate --n 50 at any seed) threw "box too small" at phi ~ 0.24. Now they jam, with a contact
// backbone and without overlaps; only boxes truly too small throw (N = 20, at phi 0.48).
TEST(HardSphere, SmallBoxesWithSingleCellAxesJam) {
  for (const auto& [n, seed] : std::vector<std::pair<int, int>>{{32, 1}, {50, 1}, {50, 2}}) {
    SCOPED_TRACE("N = " + std::to_string(n) + " seed " + std::to_string(seed));
    State st = MonoGas(n, 0.2, seed);
    HardSphereOptions o;  // what `jampack generate --n N --seed S` runs
    o.seed = seed;
    HardSphereSummary s;
    ASSERT_NO_THROW(s = RunHardSphere(o, st));
    EXPECT_EQ(s.termination, Termination::kConverged) << s.message;
    EXPECT_GE(s.reduced_pressure, o.jam_pressure);
    EXPECT_GT(s.nonrattlers, 0u) << s.verdict;
    EXPECT_GE(WorstRelativeGap(st.packing), -1e-12);
    EXPECT_GT(s.phi, 0.60);
    EXPECT_LT(s.phi, M_PI / std::sqrt(18.0));
  }
  State tiny = MonoGas(20, 0.2, 1);
  HardSphereOptions o;
  try {
    RunHardSphere(o, tiny);
    ADD_FAILURE() << "N = 20 should not fit";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("box too small"), std::string::npos) << e.what();
  }
}

// `jampack generate --n 100 --seed 2` (rate 1e-2) crystallises: the spheres fill a 3x3x3-cell
// FCC lattice (108 sites) with 8 vacancies, whose close-packed rows of 6 spheres wrap the box
// along a face diagonal. The rows straighten at sqrt(2) L = 6 d, i.e. at exactly
// phi = (100/108) pi/sqrt(18), where the pressure diverges with each row sphere holding only two
// collinear contacts: no rigid backbone. The stage must report that as a failure (not as a
// jammed packing), without an overlap. Pinned to this trajectory: if an engine change makes
// seed 2 amorphous, pick another seed that crystallises (slower rates at N = 100 do).
TEST(HardSphere, CrystalliteWithoutBackboneIsAFailureNotAJam) {
  State st = MonoGas(100, 0.2, 2);
  HardSphereOptions o;
  o.seed = 2;
  const HardSphereSummary s = RunHardSphere(o, st);
  std::printf("%s\n%s\n", s.BriefReport().c_str(), s.verdict.c_str());
  const double phi_rows = 100.0 / 108.0 * M_PI / std::sqrt(18.0);
  EXPECT_LT(RelDiff(s.phi, phi_rows), 1e-7);
  EXPECT_LT(RelDiff(st.packing.PackingFraction(), phi_rows), 1e-7);
  EXPECT_GT(s.q6, 0.3);  // crystalline (FCC 0.575; amorphous N = 100 packings 0.08-0.14)
  EXPECT_GE(s.reduced_pressure, o.jam_pressure);
  EXPECT_EQ(s.nonrattlers, 0u) << s.verdict;
  EXPECT_EQ(s.termination, Termination::kFailure);
  EXPECT_NE(s.message.find("without a rigid contact network"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("crystallite"), std::string::npos) << s.message;
  EXPECT_GE(WorstRelativeGap(st.packing), -1e-12);
  EXPECT_GE(s.min_relative_gap, -1e-12);
}

// (f) The random gas.
TEST(RandomGas, NoOverlapsExactPhi) {
  for (double phi : {0.05, 0.2, 0.3}) {
    const State st = MonoGas(1000, phi, 7);
    SCOPED_TRACE(phi);
    ASSERT_EQ(st.packing.size(), 1000u);
    EXPECT_LT(RelDiff(st.packing.PackingFraction(), phi), 1e-12);
    EXPECT_GT(MinimumGap(st.packing).min_relative_gap, 0.0);
    std::string why;
    EXPECT_TRUE(st.IsValid(&why)) << why;
    EXPECT_TRUE(st.packing.box.IsOrthorhombic());
    const Vec3 L = st.packing.box.Lengths();
    EXPECT_EQ(L[0], L[1]);
    EXPECT_EQ(L[0], L[2]);
  }
}

TEST(RandomGas, BidisperseWorks) {
  for (double ratio : {1.4, 5.0}) {
    const std::vector<double> radii = Bidisperse(1000, ratio, 3);
    const State st = MakeRandomGas(radii, 0.2, 3);
    SCOPED_TRACE(ratio);
    EXPECT_EQ(st.packing.radius, radii);  // radii kept in the given order
    EXPECT_LT(RelDiff(st.packing.PackingFraction(), 0.2), 1e-12);
    EXPECT_GT(MinimumGap(st.packing).min_relative_gap, 0.0);
    // Brute-force check as well (independent of the cell list in MinimumGap).
    double worst = 1e300;
    for (std::size_t i = 0; i < radii.size(); ++i)
      for (std::size_t j = i + 1; j < radii.size(); ++j) {
        const double d = st.packing.box.MinimumImage(st.packing.position[j] - st.packing.position[i]).norm();
        worst = std::min(worst, d / (radii[i] + radii[j]) - 1.0);
      }
    EXPECT_GT(worst, 0.0);
  }
}

TEST(RandomGas, RejectsBadInput) {
  EXPECT_THROW(MakeRandomGas({}, 0.2, 1), Error);
  EXPECT_THROW(MakeRandomGas(std::vector<double>(10, kR), 0.0, 1), Error);
  EXPECT_THROW(MakeRandomGas(std::vector<double>(10, kR), 0.31, 1), Error);
  EXPECT_THROW(MakeRandomGas({kR, -kR, kR}, 0.2, 1), Error);
  EXPECT_THROW(MakeRandomGas({kR, std::nan(""), kR}, 0.2, 1), Error);
}

// Keeps every checkpoint snapshot the stage offers.
class KeepCheckpoints : public Reporter {
 public:
  void OnCheckpoint(const State& snapshot) override { snapshots.push_back(snapshot); }
  std::vector<State> snapshots;
};

TEST(HardSphere, ResumedFromACheckpointEndsInTheSameBits) {
  HardSphereOptions o;  // to jamming (reduced pressure 1e12)
  o.growth_rate = 0.03;
  o.seed = 3;
  const State gas = MonoGas(300, 0.2, 3);
  State plain = gas;
  const HardSphereSummary ref = RunHardSphere(o, plain);
  ASSERT_EQ(ref.termination, Termination::kConverged) << ref.message;

  HardSphereOptions ck = o;
  ck.checkpoint_seconds = 1e-12;  // one at every global synchronisation
  KeepCheckpoints keep;
  State with = gas;
  const HardSphereSummary s = RunHardSphere(ck, with, &keep);
  ASSERT_GE(keep.snapshots.size(), 3u);
  // Taking checkpoints does not change the run.
  EXPECT_EQ(s.events, ref.events);
  EXPECT_EQ(with.packing.position, plain.packing.position);

  for (std::size_t k : {std::size_t(0), keep.snapshots.size() / 2, keep.snapshots.size() - 1}) {
    State r = keep.snapshots[k];
    ASSERT_TRUE(r.meta.contains("hard_sphere_engine"));
    HardSphereOptions ro = o;
    ro.resume = true;
    const HardSphereSummary rs = RunHardSphere(ro, r);
    ASSERT_EQ(rs.termination, Termination::kConverged) << rs.message;
    EXPECT_EQ(r.packing.position, plain.packing.position) << "resumed from checkpoint " << k;
    EXPECT_EQ(r.packing.box.Lengths(), plain.packing.box.Lengths());
    EXPECT_EQ(rs.events, ref.events);
    EXPECT_EQ(rs.collisions, ref.collisions);
    EXPECT_EQ(rs.rescales, ref.rescales);
    EXPECT_EQ(rs.reduced_pressure, ref.reduced_pressure);
    EXPECT_EQ(rs.history.size(), ref.history.size());
    EXPECT_EQ(rs.phi_initial, ref.phi_initial);
    EXPECT_EQ(rs.contacts_nonrattler, ref.contacts_nonrattler);
  }

  // A resume needs the engine state, written with the same options.
  State no_engine = gas;
  HardSphereOptions ro = o;
  ro.resume = true;
  EXPECT_THROW(RunHardSphere(ro, no_engine), Error);
  State other = keep.snapshots[0];
  ro.growth_rate = 0.02;
  try {
    RunHardSphere(ro, other);
    ADD_FAILURE() << "a checkpoint of another growth rate was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("other hard-sphere options"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace jampack
