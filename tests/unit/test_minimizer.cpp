// Minimiser oracles (FIRE 2.0 and NLopt L-BFGS behind Minimize):
//  - a random soft Hertz glass (N = 100 placed at random at phi = 0.7) relaxes until every
//    non-rattler's net force is < 1e-10 of the mean contact force, with either method;
//  - a perturbed compressed FCC crystal returns to the perfect lattice (to 1e-9 R, after
//    removing the global translation) and to its analytic energy with both methods;
//  - FIRE's energies at accepted steps (P = F.v > 0) do not increase (measured, see the test);
//  - a dilute random packing (phi = 0.3) relaxes to zero energy and is reported unjammed;
//  - budgets, the reporter and option validation;
//  - the force loop's threads change no bit of a minimisation (positions, energy, counts);
//  - the AVX2 and SSE2 forms of the L-BFGS vector loops (src/soft/vector_ops.h) and of the force
//    loop's Hertz terms give the same bits, loop by loop and for whole L-BFGS and FIRE runs;
//  - with a target pressure (box a variable): a perturbed FCC crystal reaches the analytic
//    lattice constant for that pressure with every method; a glass ends at a minimum of U + p V.
#include "jampack/soft/minimizer.h"

#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"

#include "support/lattice.h"
#include "../../src/soft/vector_ops.h"  // internal: the two forms of the vector loops

#include <random>
#include <vector>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ostream>

namespace jampack {
// Readable parameter names in the test listing.
inline void PrintTo(MinimizerOptions::Method m, std::ostream* os) { *os << MethodName(m); }

namespace {

const double kR = 1e-4;  // grain radius [m]

// n equal spheres at uniformly random positions, box sized for packing fraction phi.
Packing RandomPacking(std::size_t n, double phi, std::uint64_t seed) {
  Packing p;
  const double L = std::cbrt(n * 4.0 / 3.0 * M_PI * kR * kR * kR / phi);
  p.box = Box::Cubic(L);
  Rng rng(seed);
  for (std::size_t i = 0; i < n; ++i) {
    p.radius.push_back(kR);
    p.position.push_back(Vec3(rng.Uniform(0, L), rng.Uniform(0, L), rng.Uniform(0, L)));
  }
  return p;
}

// FCC crystal of cells^3 cubic cells, lattice constant a [m].
Packing Fcc(int cells, double a, double R) { return testing_support::Fcc(cells, a, R); }

// Every grain displaced at random by ~3e-3 R (seed 5).
Packing Perturbed(Packing p) {
  Rng rng(5);
  for (Vec3& x : p.position) x += 3e-3 * kR * Vec3(rng.Normal(), rng.Normal(), rng.Normal());
  return p;
}

ContactLaw Glass() { return ContactLaw{}; }  // Hertz, G = 29 GPa, nu = 0.2

MinimizerOptions Method(MinimizerOptions::Method m) {
  MinimizerOptions o;
  o.method = m;
  return o;
}

// Independent check: max over non-rattlers (recursive, < 4 contacts) of |F_i| / <F_n>.
struct ForceCheck {
  double residual = 0.0;
  double energy = 0.0;
  std::size_t contacts = 0, rattlers = 0;
};
ForceCheck CheckForces(const Packing& p, const ContactLaw& law) {
  VerletList list(0.1 * kR);
  list.Build(p);
  const EnergyResult r = ComputeEnergy(p, law, list, true);
  ContactNetworkOptions co;
  co.gap_tolerance = 0.0;  // any overlap is a contact
  const ContactNetwork net = FindContacts(p, co);
  ForceCheck c;
  c.energy = r.energy;
  c.contacts = r.contacts.size();
  c.rattlers = net.n_rattlers;
  double fsum = 0.0;
  for (const PairContact& pc : r.contacts) fsum += pc.normal_force;
  if (r.contacts.empty()) return c;
  const double fbar = fsum / static_cast<double>(r.contacts.size());
  double fmax = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (!net.rattler[i]) fmax = std::max(fmax, r.force[i].norm());
  c.residual = fmax / fbar;
  return c;
}

void Print(const char* what, const MinimizerSummary& s) {
  std::printf("  %-22s %s\n", what, s.BriefReport().c_str());
  std::printf("  %-22s %s\n", "", s.message.c_str());
  std::printf("  %-22s restarts %lld, neighbour builds %lld, accepted %lld, energy increases %lld "
              "(max relative %.3e)\n", "", static_cast<long long>(s.restarts),
              static_cast<long long>(s.neighbor_builds), static_cast<long long>(s.accepted_steps),
              static_cast<long long>(s.energy_increases), s.max_energy_increase);
}

std::string MethodTag(MinimizerOptions::Method m) {
  return m == MinimizerOptions::Method::kFire ? "Fire" : m == MinimizerOptions::Method::kLbfgs ? "Lbfgs" : "Nlopt";
}

class GlassMethods : public ::testing::TestWithParam<MinimizerOptions::Method> {};

TEST_P(GlassMethods, RandomGlassReachesForceBalance) {
  Packing p = RandomPacking(100, 0.7, 11);
  const double e0 = CheckForces(p, Glass()).energy;
  const MinimizerSummary s = Minimize(Method(GetParam()), Glass(), p);
  Print(MethodName(GetParam()), s);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_FALSE(s.unjammed);
  const ForceCheck c = CheckForces(p, Glass());
  std::printf("  independent residual (non-rattlers) %.3e, %zu contacts, %zu rattlers\n",
              c.residual, c.contacts, c.rattlers);
  EXPECT_LT(c.residual, 1e-10);
  EXPECT_GT(c.contacts, 3u * 100u);  // phi = 0.7 is well above jamming: z > 6
  EXPECT_LT(c.energy, e0);
  EXPECT_NEAR(s.energy / c.energy, 1.0, 1e-12);  // the summary describes the returned positions
  EXPECT_LT(s.max_overlap, 0.2);
}

// The three methods, for every suite that runs them all.
auto AllMethods() {
  return ::testing::Values(MinimizerOptions::Method::kFire, MinimizerOptions::Method::kLbfgs,
                           MinimizerOptions::Method::kNlopt);
}

INSTANTIATE_TEST_SUITE_P(Minimizer, GlassMethods,
                         AllMethods(),
                         [](const auto& info) { return MethodTag(info.param); });

// Both methods from the same start. On the random glass above they find different local minima
// (seed 11: 3.280e-3 J with FIRE, 3.824e-3 J with L-BFGS), so the comparison uses a landscape with one known minimum: a
// compressed FCC crystal (delta = 1e-2 R on all 12 bonds) with every grain displaced at random
// by ~3e-3 R. Both must return the perfect lattice (up to a global translation) to 1e-9 R and
// its analytic energy U = 6 N (8/15) E* sqrt(R/2) delta^(5/2) to 1e-9.
class CrystalMethods : public ::testing::TestWithParam<MinimizerOptions::Method> {};

TEST_P(CrystalMethods, PerturbedFccReturnsToTheLattice) {
  const double delta = 1e-2 * kR;
  const double a = std::sqrt(2.0) * (2.0 * kR - delta);  // nearest-neighbour distance a/sqrt(2)
  const Packing lattice = Fcc(3, a, kR);
  Packing p = Perturbed(lattice);
  const MinimizerSummary s = Minimize(Method(GetParam()), Glass(), p);
  Print(MethodName(GetParam()), s);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;

  Vec3 mean = Vec3::Zero();
  std::vector<Vec3> u(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    u[i] = p.box.MinimumImage(p.position[i] - lattice.position[i]);
    mean += u[i];
  }
  mean /= static_cast<double>(p.size());
  double worst = 0.0;
  for (const Vec3& d : u) worst = std::max(worst, (d - mean).norm());
  std::printf("  max deviation from the lattice %.3e R (translation %.3e R)\n", worst / kR,
              mean.norm() / kR);
  EXPECT_LT(worst, 1e-9 * kR);

  const double estar = EffectiveYoungModulus(Glass().material);
  const double u_pair = 8.0 / 15.0 * estar * std::sqrt(kR / 2.0) * std::pow(delta, 2.5);
  const double u_exact = 6.0 * static_cast<double>(p.size()) * u_pair;
  std::printf("  energy %.15g J, analytic %.15g J, relative %.3e\n", s.energy, u_exact,
              s.energy / u_exact - 1.0);
  EXPECT_NEAR(s.energy / u_exact, 1.0, 1e-9);
  EXPECT_EQ(s.contacts, 6u * p.size());
}

INSTANTIATE_TEST_SUITE_P(Minimizer, CrystalMethods,
                         AllMethods(),
                         [](const auto& info) { return MethodTag(info.param); });

// Target pressure (the box a variable too, enthalpy U + p V). Analytic oracle: an FCC crystal
// of Hertz spheres under pressure p has all 12 bonds at overlap delta with p = 8 F(delta) d / a^3
// (N_c = 6 N contacts of force F at distance d = a / sqrt(2), V = N a^3 / 4). From the lattice
// at delta = 1e-2 R, perturbed by ~3e-3 R, with a target of 1.5x its pressure, every method must
// reach the box length cells * a(p) to 1e-9 and the target pressure to 1e-9.
class CrystalBarostat : public ::testing::TestWithParam<MinimizerOptions::Method> {};

TEST_P(CrystalBarostat, FccUnderPressureReachesTheAnalyticLattice) {
  const double estar = EffectiveYoungModulus(Glass().material);
  auto pressure = [&](double delta) {  // FCC lattice pressure at bond overlap delta [Pa]
    const double d = 2.0 * kR - delta, a = std::sqrt(2.0) * d;
    const double F = 4.0 / 3.0 * estar * std::sqrt(kR / 2.0) * std::pow(delta, 1.5);
    return 8.0 * F * d / (a * a * a);
  };
  const double delta0 = 1e-2 * kR;
  const double target = 1.5 * pressure(delta0);
  double lo = delta0, hi = 4.0 * delta0;  // bisection for p(delta) = target
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (pressure(mid) < target ? lo : hi) = mid;
  }
  const double delta_t = 0.5 * (lo + hi);
  const double L_exact = 3.0 * std::sqrt(2.0) * (2.0 * kR - delta_t);
  const double a0 = std::sqrt(2.0) * (2.0 * kR - delta0);
  Packing p = Perturbed(Fcc(3, a0, kR));
  MinimizerOptions o = Method(GetParam());
  o.target_pressure = target;
  o.pressure_tolerance = 1e-10;
  const MinimizerSummary s = Minimize(o, Glass(), p);
  Print(MethodName(GetParam()), s);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  const double L = p.box.Lengths()[0];
  std::printf("  box %.15g m, analytic %.15g m (relative %.3e); p %.12g Pa, target %.12g Pa\n", L, L_exact,
              L / L_exact - 1.0, s.pressure, target);
  EXPECT_NEAR(L / L_exact, 1.0, 1e-9);
  EXPECT_NEAR(s.pressure / target, 1.0, 1e-9);
  EXPECT_NEAR(s.box_scale, L / (3.0 * a0), 1e-12);
  EXPECT_EQ(s.contacts, 6u * p.size());
}

INSTANTIATE_TEST_SUITE_P(Minimizer, CrystalBarostat,
                         AllMethods(),
                         [](const auto& info) { return MethodTag(info.param); });

// On a disordered packing there is no closed form, but the result must be a minimum of the
// enthalpy H = U + p V over the box size: minimising at fixed box after scaling it by 1 -+ 1e-4
// (affinely) gives H above the barostat's value on both sides, and the fixed-box minimisation
// of the barostat's own state leaves its pressure unchanged (to 1e-9).
TEST(Minimizer, BarostatStateMinimisesTheEnthalpy) {
  Packing p = RandomPacking(200, 0.7, 13);
  MinimizerOptions o = Method(MinimizerOptions::Method::kLbfgs);
  o.target_pressure = 2e8;
  o.pressure_tolerance = 1e-10;
  const MinimizerSummary s = Minimize(o, Glass(), p);
  Print("L-BFGS + box", s);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_NEAR(s.pressure / o.target_pressure, 1.0, 1e-9);
  const double h0 = s.energy + o.target_pressure * p.box.Volume();
  MinimizerOptions fixed = Method(MinimizerOptions::Method::kLbfgs);
  {
    Packing q = p;
    const MinimizerSummary f = Minimize(fixed, Glass(), q);
    ASSERT_EQ(f.termination, Termination::kConverged) << f.message;
    EXPECT_NEAR(f.pressure / s.pressure, 1.0, 1e-9);
  }
  for (double e : {-1e-4, 1e-4}) {
    Packing q = p;
    const double f = 1.0 + e;
    q.box = q.box.Scaled(f);
    for (Vec3& x : q.position) x *= f;
    const MinimizerSummary m = Minimize(fixed, Glass(), q);
    ASSERT_EQ(m.termination, Termination::kConverged) << m.message;
    const double h = m.energy + o.target_pressure * q.box.Volume();
    std::printf("  box x %.4f: H - H0 = %.3e J (H0 = %.6e J)\n", f, h - h0, h0);
    EXPECT_GT(h, h0);
  }
}

// FIRE is not a descent method (it is damped dynamics), but once the restart rule has removed
// every step with P = F.v <= 0, the energies at the accepted steps should not increase. Measured
// on the glass: of 2439 accepted steps 260 show an increase, all of relative size < 4e-15, i.e.
// round-off of the energy sum near the minimum (steps there change U by less than eps U); no
// increase above round-off. So: non-increasing to round-off, not strictly.
TEST(Minimizer, FireAcceptedStepEnergiesDoNotIncrease) {
  Packing p = RandomPacking(100, 0.7, 11);
  MinimizerOptions o = Method(MinimizerOptions::Method::kFire);
  o.record_energies = true;
  const MinimizerSummary s = Minimize(o, Glass(), p);
  Print("FIRE", s);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  ASSERT_EQ(static_cast<std::int64_t>(s.energy_history.size()), s.accepted_steps);
  ASSERT_GT(s.accepted_steps, 100);
  // Independent count from the recorded history; the largest increase relative to the energy.
  std::int64_t up = 0;
  double worst = 0.0;
  for (std::size_t k = 1; k < s.energy_history.size(); ++k) {
    const double d = s.energy_history[k] - s.energy_history[k - 1];
    if (d > 0.0) {
      ++up;
      worst = std::max(worst, d / s.energy_history[k - 1]);
    }
  }
  std::printf("  accepted steps %lld, increases %lld, largest relative increase %.3e\n",
              static_cast<long long>(s.accepted_steps), static_cast<long long>(up), worst);
  // (The summary counts in reduced units; converting to J can merge near-equal neighbours.)
  EXPECT_LE(up, s.energy_increases);
  EXPECT_LT(worst, 1e-13);  // round-off only (epsilon ~ 2.2e-16 times the number of terms)
  EXPECT_LT(s.max_energy_increase, 1e-13);
  EXPECT_LE(s.energy_history.back(), s.energy_history.front() * 1e-2);  // 1.37 J -> 3.3e-3 J
  EXPECT_LE(s.energy_history.front(), s.initial_energy);
}

// Below jamming the minimum has zero energy: every overlap opens.
TEST(Minimizer, DilutePackingIsUnjammed) {
  for (auto m : {MinimizerOptions::Method::kFire, MinimizerOptions::Method::kLbfgs, MinimizerOptions::Method::kNlopt}) {
    Packing p = RandomPacking(100, 0.3, 3);
    ASSERT_GT(CheckForces(p, Glass()).contacts, 0u);  // the random start overlaps
    const MinimizerSummary s = Minimize(Method(m), Glass(), p);
    Print(MethodName(m), s);
    EXPECT_EQ(s.termination, Termination::kConverged) << s.message;
    EXPECT_TRUE(s.unjammed);
    EXPECT_NE(s.message.find("unjammed"), std::string::npos);
    // Zero energy: exactly (every contact open) or below the unjammed threshold, 1e-25 E* l^3
    // per particle (l within a factor sqrt(2) of R): overlaps below ~1e-9 R.
    const double scale = EffectiveYoungModulus(Glass().material) * kR * kR * kR;
    EXPECT_LT(s.energy / (100.0 * scale), 3e-25);
    EXPECT_LT(s.initial_energy / (100.0 * scale), 1.0);
    EXPECT_GT(s.initial_energy / (100.0 * scale), 1e-6);
    EXPECT_LT(s.max_overlap, 1e-8);
    EXPECT_LT(s.pressure, 1e-15 * EffectiveYoungModulus(Glass().material));  // FIRE: 0 exactly
  }
}

// The harmonic (O'Hern) law through the same interface: a glass at phi = 0.75 balances.
TEST(Minimizer, HarmonicGlassBalances) {
  ContactLaw law;
  law.kind = ContactLaw::kHarmonic;
  law.epsilon = 1e-6;
  Packing p = RandomPacking(100, 0.75, 13);
  const MinimizerSummary s = Minimize(Method(MinimizerOptions::Method::kFire), law, p);
  Print("FIRE harmonic", s);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_LT(CheckForces(p, law).residual, 1e-10);
}

TEST(Minimizer, IterationBudgetAndReporterStop) {
  Packing p = RandomPacking(100, 0.7, 11);
  MinimizerOptions o;
  o.max_iterations = 50;
  MinimizerSummary s = Minimize(o, Glass(), p);
  EXPECT_EQ(s.termination, Termination::kIterationBudget) << s.message;
  EXPECT_STREQ(TerminationName(s.termination), "iteration-budget");  // not the hard spheres' event budget
  EXPECT_EQ(s.iterations, 50);
  EXPECT_NE(s.message.find("iteration budget"), std::string::npos);
  EXPECT_GT(s.residual, 1e-6);

  struct Stop : Reporter {
    int calls = 0;
    bool OnProgress(const Progress& pr) override {
      ++calls;
      EXPECT_EQ(pr.stage, "minimize");
      return calls < 2;
    }
  } stop;
  for (auto m : {MinimizerOptions::Method::kFire, MinimizerOptions::Method::kLbfgs, MinimizerOptions::Method::kNlopt}) {
    stop.calls = 0;
    Packing q = RandomPacking(100, 0.7, 11);
    MinimizerOptions r = Method(m);
    r.report_every = 10;
    s = Minimize(r, Glass(), q, &stop);
    EXPECT_EQ(s.termination, Termination::kUserStopped) << s.message;
    EXPECT_EQ(stop.calls, 2);
  }
}

// An unreachable tolerance: ends on the round-off floor (accepted) or as a failure (refused).
TEST(Minimizer, RoundoffFloorIsReportedHonestly) {
  for (bool accept : {true, false}) {
    Packing p = RandomPacking(100, 0.7, 11);
    MinimizerOptions o;
    o.force_tolerance = 1e-17;
    o.stall_iterations = 2000;
    o.accept_roundoff_floor = accept;
    const MinimizerSummary s = Minimize(o, Glass(), p);
    Print(accept ? "FIRE floor accepted" : "FIRE floor refused", s);
    EXPECT_EQ(s.roundoff_limited, accept);
    EXPECT_EQ(s.termination, accept ? Termination::kConverged : Termination::kFailure) << s.message;
    EXPECT_LT(s.residual, 1e-11);
    EXPECT_GT(s.roundoff_floor, 0.0);
    EXPECT_LE(s.residual, o.roundoff_factor * s.roundoff_floor * 1.01);
  }
}

TEST(Minimizer, OptionValidation) {
  std::string why;
  EXPECT_TRUE(MinimizerOptions{}.IsValid(&why)) << why;
  auto bad = [](auto mutate, const char* needle) {
    MinimizerOptions o;
    mutate(o);
    std::string w;
    EXPECT_FALSE(o.IsValid(&w));
    EXPECT_NE(w.find(needle), std::string::npos) << w;
    Packing p = RandomPacking(64, 0.7, 1);
    try {
      Minimize(o, Glass(), p);
      ADD_FAILURE() << "no throw for " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  bad([](MinimizerOptions& o) { o.force_tolerance = 0.0; }, "force tolerance");
  bad([](MinimizerOptions& o) { o.force_tolerance = std::nan(""); }, "force tolerance");
  bad([](MinimizerOptions& o) { o.max_iterations = 0; }, "max iterations");
  bad([](MinimizerOptions& o) { o.fire.dt_max = 0.01; }, "time steps");
  bad([](MinimizerOptions& o) { o.fire.f_dec = 1.5; }, "f_dec");
  bad([](MinimizerOptions& o) { o.fire.alpha_start = 0.0; }, "alpha_start");
  bad([](MinimizerOptions& o) { o.lbfgs_memory = 0; }, "L-BFGS memory");
  bad([](MinimizerOptions& o) { o.verlet_skin = -1.0; }, "Verlet skin");
  bad([](MinimizerOptions& o) { o.threads = 0; }, "threads must be in [1, 256]");
  bad([](MinimizerOptions& o) { o.threads = 257; }, "threads must be in [1, 256]");
  bad([](MinimizerOptions& o) { o.method = static_cast<MinimizerOptions::Method>(7); }, "unknown method");

  // Invalid law and packing.
  ContactLaw law = Glass();
  law.material.poisson = 0.7;
  Packing p = RandomPacking(64, 0.7, 1);
  EXPECT_THROW(Minimize(MinimizerOptions{}, law, p), Error);
  p.radius[3] = -1.0;
  EXPECT_THROW(Minimize(MinimizerOptions{}, Glass(), p), Error);
  Packing empty;
  empty.box = Box::Cubic(1e-3);
  EXPECT_THROW(Minimize(MinimizerOptions{}, Glass(), empty), Error);
}

}  // namespace
}  // namespace jampack

namespace jampack {
namespace {

// The three methods from one start in one basin: a glass minimised once (FIRE), every grain then
// displaced by ~1e-3 R. Each method must come back to the same minimum: pressure to 1e-9
// relative, energy to 1e-9, positions to 1e-7 R (up to the global translation, fixed here by the
// mean displacement).
TEST(Minimizer, AllMethodsReachTheSameMinimum) {
  Packing base = RandomPacking(100, 0.7, 11);
  MinimizerOptions o = Method(MinimizerOptions::Method::kFire);
  ASSERT_EQ(Minimize(o, Glass(), base).termination, Termination::kConverged);
  const MinimizerSummary ref = Minimize(o, Glass(), base);  // polish once more
  std::vector<int> z(base.size(), 0);  // rattlers (fewer than 4 contacts) do not come back
  {
    VerletList v(0.1 * kR);
    v.Build(base);
    for (const PairContact& c : ComputeEnergy(base, Glass(), v, true).contacts) ++z[c.i], ++z[c.j];
  }
  Packing start = base;
  Rng rng(21);
  for (Vec3& x : start.position) x += 1e-3 * kR * Vec3(rng.Normal(), rng.Normal(), rng.Normal());
  for (auto m : {MinimizerOptions::Method::kFire, MinimizerOptions::Method::kLbfgs, MinimizerOptions::Method::kNlopt}) {
    Packing p = start;
    const MinimizerSummary s = Minimize(Method(m), Glass(), p);
    Print(MethodName(m), s);
    ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
    EXPECT_NEAR(s.pressure, ref.pressure, 1e-9 * ref.pressure) << MethodName(m);
    EXPECT_NEAR(s.energy, ref.energy, 1e-9 * ref.energy) << MethodName(m);
    Vec3 mean = Vec3::Zero();
    double cnt = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (z[i] >= 4) mean += p.box.MinimumImage(p.position[i] - base.position[i]), cnt += 1.0;
    mean /= cnt;
    double worst = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (z[i] >= 4) worst = std::max(worst, (p.box.MinimumImage(p.position[i] - base.position[i]) - mean).norm());
    EXPECT_LT(worst, 1e-7 * kR) << MethodName(m);
  }
}

// A random glass of N = 300 (5 summation blocks of the force loop) minimised with 1 and with 2
// force-loop threads: the same returned positions, energy, residual and counts, bit for bit.
class ThreadedMethods : public ::testing::TestWithParam<MinimizerOptions::Method> {};

TEST_P(ThreadedMethods, TwoThreadsGiveTheSameBitsAsOne) {
  const Packing start = RandomPacking(300, 0.7, 23);
  Packing p1 = start, p2 = start;
  MinimizerOptions o = Method(GetParam());
  o.threads = 1;
  const MinimizerSummary s1 = Minimize(o, Glass(), p1);
  o.threads = 2;
  const MinimizerSummary s2 = Minimize(o, Glass(), p2);
  Print(MethodName(GetParam()), s2);
  ASSERT_EQ(s1.termination, Termination::kConverged) << s1.message;
  ASSERT_EQ(s2.termination, Termination::kConverged) << s2.message;
  EXPECT_GT(s1.contacts, 3u * 300u);
  EXPECT_EQ(s1.iterations, s2.iterations);
  EXPECT_EQ(s1.evaluations, s2.evaluations);
  EXPECT_EQ(s1.neighbor_builds, s2.neighbor_builds);
  EXPECT_EQ(s1.contacts, s2.contacts);
  EXPECT_EQ(std::memcmp(&s1.energy, &s2.energy, sizeof(double)), 0) << s1.energy << " vs " << s2.energy;
  EXPECT_EQ(std::memcmp(&s1.residual, &s2.residual, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&s1.pressure, &s2.pressure, sizeof(double)), 0);
  ASSERT_EQ(p1.position.size(), p2.position.size());
  for (std::size_t i = 0; i < p1.size(); ++i)
    ASSERT_EQ(std::memcmp(p1.position[i].data(), p2.position[i].data(), 3 * sizeof(double)), 0) << "grain " << i;
  EXPECT_NE(std::memcmp(p1.position[0].data(), start.position[0].data(), 3 * sizeof(double)), 0);  // it moved
}

INSTANTIATE_TEST_SUITE_P(Minimizer, ThreadedMethods,
                         AllMethods(),
                         [](const auto& info) { return MethodTag(info.param); });

// Restores the start-up choice of the vector loops' form at the end of a test.
struct WideGuard {
  bool before = vec::SetWide(true);
  ~WideGuard() { vec::SetWide(before); }
};

// Dot and AxpyDot (with and without the next dot product) in AVX2 and in SSE2 form, on random
// vectors of every length 0..67 (each tail length) and 3001, with entries spread over 24
// decades: the same bits.
TEST(VectorOps, WideAndNarrowFormsGiveTheSameBits) {
  WideGuard guard;
  if (!vec::SetWide(true)) GTEST_SKIP() << "no AVX2 on this CPU: only the SSE2 form runs";
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), e(-12.0, 12.0);
  auto draw = [&](std::size_t m) {
    std::vector<double> v(m);
    for (double& x : v) x = u(g) * std::pow(10.0, e(g));
    return v;
  };
  std::vector<std::size_t> lengths;
  for (std::size_t m = 0; m < 68; ++m) lengths.push_back(m);
  lengths.push_back(3001);
  for (std::size_t m : lengths) {
    const std::vector<double> a = draw(m), b = draw(m), w = draw(m), d0 = draw(m);
    const double c = u(g) * 1e3;
    double dot[2], axd[2];
    std::vector<double> d[2], d_nw[2];
    for (int wide = 0; wide < 2; ++wide) {
      vec::SetWide(wide == 1);
      dot[wide] = vec::Dot(a.data(), b.data(), m);
      d[wide] = d0;
      axd[wide] = vec::AxpyDot(d[wide].data(), a.data(), c, w.data(), m);
      d_nw[wide] = d0;
      EXPECT_EQ(vec::AxpyDot(d_nw[wide].data(), b.data(), -c, nullptr, m), 0.0);
    }
    EXPECT_EQ(std::memcmp(&dot[0], &dot[1], sizeof(double)), 0) << "Dot, m = " << m << ": " << dot[0] << " vs " << dot[1];
    EXPECT_EQ(std::memcmp(&axd[0], &axd[1], sizeof(double)), 0) << "AxpyDot, m = " << m;
    EXPECT_TRUE(d[0] == d[1]) << "AxpyDot's d, m = " << m;
    EXPECT_TRUE(d_nw[0] == d_nw[1]) << "AxpyDot's d without w, m = " << m;
    // The element-wise loops: each form against plain scalar loops.
    std::vector<double> y_ref(m), v_ref = w, dx_ref(m);
    double mabs = 0.5, mn2 = 0.0;
    for (std::size_t k = 0; k < m; ++k) {
      y_ref[k] = a[k] + c * b[k];
      v_ref[k] = 0.9 * v_ref[k] + c * b[k];
      dx_ref[k] = 0.1 * v_ref[k];
      mabs = std::max(mabs, std::fabs(a[k]));
    }
    for (std::size_t k = 0; k < m / 3; ++k) mn2 = std::max(mn2, a[k] * a[k] + b[k] * b[k] + w[k] * w[k]);
    for (int wide = 0; wide < 2; ++wide) {
      vec::SetWide(wide == 1);
      std::vector<double> y(m), v = w, dx(m);
      vec::AddScaled(y.data(), a.data(), c, b.data(), m);
      vec::FireMix(v.data(), dx.data(), b.data(), 0.9, c, 0.1, m);
      EXPECT_TRUE(y == y_ref && v == v_ref && dx == dx_ref) << "AddScaled or FireMix, m = " << m << ", wide " << wide;
      EXPECT_EQ(vec::MaxAbs(a.data(), m, 0.5), mabs) << "MaxAbs, m = " << m << ", wide " << wide;
      EXPECT_EQ(vec::MaxNorm2(a.data(), b.data(), w.data(), m / 3), mn2) << "MaxNorm2, m = " << m << ", wide " << wide;
    }
  }
  for (int wide = 0; wide < 2; ++wide) {  // a NaN element is passed over, as by std::max
    vec::SetWide(wide == 1);
    std::vector<double> x = {1.0, -7.0, std::nan(""), 2.0, 3.0, -4.0, 0.5};
    EXPECT_EQ(vec::MaxAbs(x.data(), x.size(), 0.0), 7.0) << "wide " << wide;
    EXPECT_EQ(vec::MaxNorm2(x.data(), x.data(), x.data(), x.size()), 147.0) << "wide " << wide;
  }
  // The two forms are not trivially equal: the sums are not those of one sequential chain.
  const std::vector<double> a = draw(3001), b = draw(3001);
  double chain = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) chain += a[k] * b[k];
  const double four = vec::Dot(a.data(), b.data(), a.size());
  EXPECT_NE(std::memcmp(&chain, &four, sizeof(double)), 0) << chain;
}

// Our L-BFGS and FIRE on a random glass of N = 300, with the vector loops and the force loop's
// Hertz terms (src/soft/force_field.cpp, HertzTermsWide) in either form: the same positions,
// energy and counts.
TEST(VectorOps, MinimisationsAreTheSameWithEitherForm) {
  WideGuard guard;
  if (!vec::SetWide(true)) GTEST_SKIP() << "no AVX2 on this CPU: only the SSE2 form runs";
  for (const auto method : {MinimizerOptions::Method::kLbfgs, MinimizerOptions::Method::kFire}) {
  SCOPED_TRACE(MethodName(method));
  const Packing start = RandomPacking(300, 0.7, 23);
  Packing p[2] = {start, start};
  MinimizerSummary s[2];
  for (int wide = 0; wide < 2; ++wide) {
    vec::SetWide(wide == 1);
    s[wide] = Minimize(Method(method), Glass(), p[wide]);
    ASSERT_EQ(s[wide].termination, Termination::kConverged) << s[wide].message;
  }
  EXPECT_GT(s[0].evaluations, 100);
  EXPECT_EQ(s[0].evaluations, s[1].evaluations);
  EXPECT_EQ(std::memcmp(&s[0].energy, &s[1].energy, sizeof(double)), 0) << s[0].energy << " vs " << s[1].energy;
  for (std::size_t i = 0; i < start.size(); ++i)
    ASSERT_EQ(std::memcmp(p[0].position[i].data(), p[1].position[i].data(), 3 * sizeof(double)), 0) << "grain " << i;
  }
}

}  // namespace
}  // namespace jampack
