// DEM engine oracles (physics.md §1):
//  - head-on Hertz collision of two glass spheres (R = 0.1 mm, rho = 2500, G = 29 GPa, nu = 0.2)
//    at RELATIVE approach speed v0 = 0.1 m/s (each sphere 0.05 m/s): delta_max = 3.2574e-8 m,
//    t_c = 9.587e-7 s within 0.5 %, restitution 1 +- 1e-4 without damping;
//  - with Tsuji damping the measured restitution equals e within 0.02 for v0 = 0.01, 0.1, 1 m/s;
//  - oblique impact in gross sliding: tangential impulse = mu x normal impulse, spin
//    w = 5 J_t / (2 m R); small tangential speed: |F_t| < mu F_n while the contact is loaded;
//  - |F_t| <= mu F_n at every step of a dense frictional run; energy balance to 1e-6;
//  - stop and resume through a .jpk file is bit for bit the same as one run;
//  - bad input throws Error.
#include <algorithm>
#include "jampack/dem/dem.h"

#include "jampack/core/error.h"
#include "jampack/core/rng.h"
#include "jampack/io/state_file.h"
#include "jampack/soft/minimizer.h"

#include "support/expect_error.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

namespace jampack {
namespace {

using testing_support::ExpectThrowWith;
const double kR = 1e-4;  // [m]

Material Glass(double mu = 0.0) {
  Material m;
  m.friction = mu;
  return m;
}

// Two spheres on the x axis, gap `gap` [m], approaching with relative velocity (vn along x,
// vt along y) split equally.
State Pair(double vn, double vt, double gap = 1e-7) {
  State st;
  st.packing.box = Box::Cubic(20 * kR);
  st.packing.radius = {kR, kR};
  st.packing.position = {Vec3(8 * kR, 10 * kR, 10 * kR), Vec3(10 * kR + gap, 10 * kR, 10 * kR)};
  st.velocity = {Vec3(0.5 * vn, 0.5 * vt, 0), Vec3(-0.5 * vn, -0.5 * vt, 0)};
  return st;
}

struct Collision {
  double delta_max = 0.0, contact_time = 0.0, restitution = 0.0;
  double jn = 0.0, jt = 0.0;  // impulses on particle 0 [N s] (normal -x, tangential -y)
  double spin = 0.0;          // w_z of particle 0 after [rad/s]
  double max_ratio = 0.0;     // max |F_t|/(mu F_n) while F_n > 5 % of its maximum
};

// Runs a pair collision with a frame every step; contact start and end interpolated linearly
// in the overlap between steps.
Collision Collide(double vn, double vt, DemOptions o, const Material& mat) {
  State st = Pair(vn, vt, 0.5 * vn * o.time_step);
  const Vec3 v0 = st.velocity[0];
  Collision c;
  double prev_delta = 2 * kR - (st.packing.position[1] - st.packing.position[0]).norm(), prev_t = 0.0;
  double t_in = -1.0, t_out = -1.0;
  double fmax = 0.0;
  std::vector<std::pair<double, double>> ratio;  // (F_n, |F_t|/(mu F_n))
  o.output_every = 1;
  o.on_frame = [&](const DemFrame& f) {
    const Vec3 d = (*f.position)[1] - (*f.position)[0];
    const double delta = 2 * kR - d.norm();
    if (delta > 0 && prev_delta <= 0 && t_in < 0) t_in = prev_t + (f.time - prev_t) * (-prev_delta) / (delta - prev_delta);
    if (delta <= 0 && prev_delta > 0 && t_in >= 0 && t_out < 0)
      t_out = prev_t + (f.time - prev_t) * prev_delta / (prev_delta - delta);
    c.delta_max = std::max(c.delta_max, delta);
    // Impulses in the contact frame (n from 1 to 0): velocity Verlet changes v by dt F_k per
    // step k, and the force vanishes before and after the contact.
    const Vec3 n = -d.normalized();
    const Vec3 F = (*f.force)[0];
    const double fn = F.dot(n);
    c.jn += o.time_step * fn;
    c.jt += o.time_step * (F - fn * n).norm();
    fmax = std::max(fmax, fn);
    if (delta > 0) ratio.push_back({fn, f.max_tangential_ratio});
    prev_delta = delta;
    prev_t = f.time;
    return t_out < 0;  // stop after the contact
  };
  o.steps = 100000;
  RunDem(o, mat, st);
  c.contact_time = t_out - t_in;
  (void)v0;
  c.restitution = -(st.velocity[0].x() - st.velocity[1].x()) / vn;
  c.spin = st.angular_velocity[0].z();
  for (const auto& r : ratio)
    if (r.first > 0.05 * fmax) c.max_ratio = std::max(c.max_ratio, r.second);
  return c;
}

TEST(Dem, HeadOnHertzCollision) {
  const Material mat = Glass();
  const double tc = 9.587e-7;
  EXPECT_NEAR(HertzContactTime(mat, kR, kR, 0.1), tc, 1e-3 * tc);
  DemOptions o;
  o.time_step = tc / 200;
  const Collision c = Collide(0.1, 0.0, o, mat);
  std::printf("  delta_max = %.6e m (3.2574e-8), t_c = %.6e s (9.587e-7), e = %.8f\n", c.delta_max, c.contact_time,
              c.restitution);
  EXPECT_NEAR(c.delta_max, 3.2574e-8, 0.005 * 3.2574e-8);
  EXPECT_NEAR(c.contact_time, tc, 0.005 * tc);
  EXPECT_NEAR(c.restitution, 1.0, 1e-4);
  // dt = t_c / 100 as physics.md states.
  o.time_step = tc / 100;
  const Collision c100 = Collide(0.1, 0.0, o, mat);
  EXPECT_NEAR(c100.delta_max, 3.2574e-8, 0.005 * 3.2574e-8);
  EXPECT_NEAR(c100.contact_time, tc, 0.005 * tc);
  EXPECT_NEAR(c100.restitution, 1.0, 1e-4);
}

TEST(Dem, TsujiDampingGivesTheRestitution) {
  const Material mat = Glass();
  for (double e : {0.5, 0.9}) {
    for (double v : {0.01, 0.1, 1.0}) {
      DemOptions o;
      o.restitution = e;
      o.time_step = HertzContactTime(mat, kR, kR, v) / 200;
      const Collision c = Collide(v, 0.0, o, mat);  // default: kLogarithmic
      o.damping = DemOptions::Damping::kTsujiLammps;
      const Collision cl = Collide(v, 0.0, o, mat);
      std::printf("  e = %.2f, v0 = %5.2f m/s: measured %.5f (logarithmic), %.5f (LAMMPS tsuji polynomial)\n", e, v,
                  c.restitution, cl.restitution);
      EXPECT_NEAR(c.restitution, e, 0.02);
      // LAMMPS's polynomial, fed the same e, damps less (measured 0.616 for 0.5, 0.928 for 0.9).
      EXPECT_GT(cl.restitution, e);
    }
  }
}

TEST(Dem, ObliqueImpactSlidingAndSticking) {
  const Material mat = Glass(0.3);
  const double m = 2500.0 * 4.0 / 3.0 * M_PI * kR * kR * kR;
  DemOptions o;
  o.time_step = 9.587e-7 / 200;
  o.lever_arm = DemOptions::LeverArm::kRadius;
  // Gross sliding: v_t / (mu v_n) = 33.
  const Collision s = Collide(0.1, 1.0, o, mat);
  std::printf("  sliding: J_n = %.6e, J_t = %.6e N s, J_t/J_n = %.9f, w = %.6e rad/s (5 J_t/(2 m R) = %.6e)\n", s.jn,
              s.jt, s.jt / s.jn, s.spin, 5 * s.jt / (2 * m * kR));
  EXPECT_NEAR(s.jt / s.jn, 0.3, 1e-9);
  // Particle 0 moves +y relative to 1: friction pushes it -y and spins it about -z... sign from
  // T = -R n x F_t with n = -x, F_t = -J_t y: T_z = -R (n x F_t)_z = -R ((-1)(-J_t)) < 0.
  EXPECT_NEAR(std::fabs(s.spin), 5 * s.jt / (2 * m * kR), 1e-9 * std::fabs(s.spin));
  EXPECT_LT(s.spin, 0.0);
  // LAMMPS lever R - delta/2: the spin differs by at most delta_max / (2 R).
  o.lever_arm = DemOptions::LeverArm::kLammps;
  const Collision sl = Collide(0.1, 1.0, o, mat);
  EXPECT_NEAR(sl.spin, s.spin, 0.5 * sl.delta_max / kR * std::fabs(s.spin));
  // Sticking: small tangential speed, |F_t| < mu F_n while loaded.
  const Collision k = Collide(0.1, 0.002, o, mat);
  std::printf("  sticking: max |F_t|/(mu F_n) = %.4f (F_n > 5 %% of max), J_t/J_n = %.5f\n", k.max_ratio, k.jt / k.jn);
  EXPECT_LT(k.max_ratio, 1.0);
  EXPECT_LT(std::fabs(k.jt / k.jn), 0.3);
}

// 100 spheres (radii R(1 +- 5 %)) at random at phi, minimised with Hertz (jammed above
// phi ~ 0.64, else just touching), then random velocities v_rms [m/s] and spins v_rms / R.
State Dense(std::uint64_t seed, double phi = 0.645, double v_rms = 0.3) {
  State st;
  Packing& p = st.packing;
  const double L = std::cbrt(100 * 4.0 / 3.0 * M_PI * kR * kR * kR / phi);
  p.box = Box::Cubic(L);
  Rng rng(seed);
  for (int i = 0; i < 100; ++i) {
    p.radius.push_back(kR * (1.0 + 0.1 * (rng.Uniform() - 0.5)));
    p.position.push_back(Vec3(rng.Uniform(0, L), rng.Uniform(0, L), rng.Uniform(0, L)));
  }
  MinimizerOptions mo;
  mo.method = MinimizerOptions::Method::kLbfgs;
  Minimize(mo, ContactLaw{}, p);
  for (int i = 0; i < 100; ++i) {
    st.velocity.push_back(v_rms / std::sqrt(3.0) * Vec3(rng.Normal(), rng.Normal(), rng.Normal()));
    st.angular_velocity.push_back(v_rms / std::sqrt(3.0) / kR * Vec3(rng.Normal(), rng.Normal(), rng.Normal()));
  }
  return st;
}

// One dense frictional run with normal and tangential damping (lever R so that the tangential
// force does exactly the work -F_t.v_t); dt = f dt_R for 40 dt_R.
DemSummary DenseRun(double f, double* worst, std::size_t* max_contacts, std::size_t* sliding) {
  const Material mat = Glass(0.3);
  // phi = 0.62 (dense but unjammed) at 1 m/s: ~50 collisions per grain in the run.
  State st = Dense(3, 0.62, 1.0);
  DemOptions o;
  o.restitution = 0.7;
  o.tangential_damping = 1.0;
  o.lever_arm = DemOptions::LeverArm::kRadius;
  o.time_step = f * RayleighTime(mat, 0.95 * kR);
  o.steps = std::int64_t(40 / f);
  o.output_every = 1;
  o.on_frame = [&](const DemFrame& fr) {
    *worst = std::max(*worst, fr.max_tangential_ratio);
    *max_contacts = std::max(*max_contacts, fr.contacts);
    *sliding = std::max(*sliding, fr.sliding_contacts);
    return true;
  };
  return RunDem(o, mat, st);
}

TEST(Dem, CoulombCapAndEnergyBalanceInADensePacking) {
  double worst = 0.0;
  std::size_t max_contacts = 0, sliding = 0;
  const DemSummary s = DenseRun(0.005, &worst, &max_contacts, &sliding);
  std::printf("  %s\n  initial %.6e J, stiffness change %.3e J, relative energy error %.3e, max |F_t|/(mu F_n) = %.15f, "
              "max contacts %zu, max sliding %zu\n",
              s.BriefReport().c_str(), s.initial_energy, s.stiffness_change, s.energy_error / s.initial_energy, worst,
              max_contacts, sliding);
  EXPECT_EQ(s.termination, Termination::kConverged);
  EXPECT_GT(max_contacts, 30u);
  EXPECT_GT(sliding, 0u);
  EXPECT_LE(worst, 1.0 + 1e-12);
  EXPECT_GT(s.dissipated, 0.5 * s.initial_energy);
  EXPECT_LT(std::fabs(s.energy_error), 1e-6 * s.initial_energy);
  // The residual is velocity Verlet's O(dt^2) error, not bookkeeping: twice the step, ~4x the
  // error (measured 2.0e-6 at 0.01 dt_R, 5e-7 at 0.005 dt_R).
  double w2 = 0.0;
  std::size_t c2 = 0, s2 = 0;
  const DemSummary d = DenseRun(0.01, &w2, &c2, &s2);
  const double ratio = d.energy_error / s.energy_error;
  std::printf("  error ratio (2 dt : dt) = %.3f\n", ratio);
  EXPECT_GT(ratio, 3.0);
  EXPECT_LT(ratio, 5.5);
}

// Box control: compressing the box (isotropic, then along z only) does work on the grains;
// the ledger closes with that work to the same O(dt^2) accuracy as without the box, and the box
// lengths follow L exp(rate t) exactly.
TEST(Dem, StrainRateWorkClosesTheEnergyBalance) {
  const Material mat = Glass(0.3);
  for (const Vec3 rate : {Vec3(-1, -1, -1), Vec3(0, 0, -3)}) {
    State st = Dense(3, 0.62, 0.2);
    const Vec3 L0 = st.packing.box.Lengths();
    DemOptions o;
    o.restitution = 0.7;
    o.tangential_damping = 1.0;
    o.lever_arm = DemOptions::LeverArm::kRadius;
    o.time_step = 0.005 * RayleighTime(mat, 0.95 * kR);
    o.steps = 8000;
    // strain rate in units of 1/(time of the run): 1 % (isotropic) / 3 % (z) over the run
    o.strain_rate = rate * (0.01 / (o.steps * o.time_step));
    const DemSummary s = RunDem(o, mat, st);
    std::printf("  rate (%g, %g, %g): %s; box work %.4e J, relative error %.3e\n", rate.x(), rate.y(), rate.z(),
                s.BriefReport().c_str(), s.box_work, s.energy_error / (s.initial_energy + s.box_work));
    ASSERT_EQ(s.termination, Termination::kConverged);
    EXPECT_GT(s.box_work, 0.1 * s.initial_energy);  // compression against repulsive contacts
    EXPECT_LT(std::fabs(s.energy_error), 1e-6 * (s.initial_energy + s.box_work));
    const Vec3 L = st.packing.box.Lengths();
    for (int k = 0; k < 3; ++k) {
      double expect = L0[k];
      for (std::int64_t n = 0; n < o.steps; ++n) expect *= std::exp(o.strain_rate[k] * o.time_step);
      EXPECT_EQ(L[k], expect) << k;  // the same product of factors, bit for bit
    }
    if (rate.x() == 0.0) EXPECT_EQ(L.x(), L0.x());
  }
}

// Stress servo: a jammed frictional packing is driven to a target sigma_zz (twice the start's)
// with x and y fixed, and to a target pressure (half the start's) by isotropic strain. Each
// ends within 1e-3 of its target with the box still moving at < 1 % of the servo's largest
// rate; untouched axes keep their length bit for bit, and the isotropic servo keeps the cube a
// cube bit for bit (the same factor on every axis).
TEST(Dem, ServoHoldsSigmaZzAndPressure) {
  const Material mat = Glass(0.3);
  const State start = Dense(4, 0.645, 0.0);
  DemOptions o;
  o.restitution = 0.5;
  o.time_step = 0.1 * RayleighTime(mat, 0.95 * kR);
  o.global_damping = 1.0 / (200.0 * o.time_step);
  o.steps = 0;
  State probe = start;
  const DemSummary s0 = RunDem(o, mat, probe);
  ASSERT_GT(s0.stress(2, 2), 1e4);
  const Vec3 L0 = start.packing.box.Lengths();
  o.servo.max_rate = 2e-6 / o.time_step;  // 2e-6 strain per step at most
  o.steps = 30000;
  {
    State st = start;
    o.servo.stress = Vec3(0, 0, 2.0 * s0.stress(2, 2));
    const DemSummary s = RunDem(o, mat, st);
    std::printf("  sigma_zz %.6g -> %.6g Pa (target %.6g), rate %.3g 1/s, E_kin/E_el %.2e\n", s0.stress(2, 2),
                s.stress(2, 2), o.servo.stress.z(), s.strain_rate.z(), s.kinetic / s.elastic_normal);
    ASSERT_EQ(s.termination, Termination::kConverged);
    EXPECT_NEAR(s.stress(2, 2) / o.servo.stress.z(), 1.0, 1e-3);
    EXPECT_LT(std::fabs(s.strain_rate.z()), 0.01 * o.servo.max_rate);
    const Vec3 L = st.packing.box.Lengths();
    EXPECT_EQ(L.x(), L0.x());
    EXPECT_EQ(L.y(), L0.y());
    EXPECT_LT(L.z(), L0.z());
    EXPECT_GT(s.stress(2, 2), s.stress(0, 0));  // uniaxial loading: sigma_zz the largest
  }
  {
    State st = start;
    o.servo.stress = Vec3::Zero();
    o.servo.pressure = 0.5 * s0.pressure;
    const DemSummary s = RunDem(o, mat, st);
    std::printf("  p %.6g -> %.6g Pa (target %.6g), rate %.3g 1/s\n", s0.pressure, s.pressure, o.servo.pressure,
                s.strain_rate.x());
    ASSERT_EQ(s.termination, Termination::kConverged);
    EXPECT_NEAR(s.pressure / o.servo.pressure, 1.0, 1e-3);
    EXPECT_LT(std::fabs(s.strain_rate.x()), 0.01 * o.servo.max_rate);
    const Vec3 L = st.packing.box.Lengths();
    EXPECT_GT(L.x(), L0.x());  // expanded
    EXPECT_EQ(L.x(), L.y());
    EXPECT_EQ(L.x(), L.z());
  }
}

// With the servo moving the box the energy ledger still closes: the box work of a varying rate
// (lever R, small dt: the O(dt^2) residual of StrainRateWorkClosesTheEnergyBalance).
TEST(Dem, ServoWorkClosesTheEnergyBalance) {
  const Material mat = Glass(0.3);
  State st = Dense(3, 0.645, 0.05);
  DemOptions o;
  o.restitution = 0.7;
  o.tangential_damping = 1.0;
  o.lever_arm = DemOptions::LeverArm::kRadius;
  o.time_step = 0.005 * RayleighTime(mat, 0.95 * kR);
  o.steps = 0;
  State probe = st;
  const double szz = RunDem(o, mat, probe).stress(2, 2);
  o.steps = 8000;
  o.servo.stress = Vec3(0, 0, 1.5 * szz);
  o.servo.max_rate = 0.02 / (o.steps * o.time_step);  // at most 2 % strain over the run
  const DemSummary s = RunDem(o, mat, st);
  std::printf("  %s; box work %.4e J, relative error %.3e\n", s.BriefReport().c_str(), s.box_work,
              s.energy_error / (s.initial_energy + s.box_work));
  ASSERT_EQ(s.termination, Termination::kConverged);
  EXPECT_GT(s.box_work, 0.05 * s.initial_energy);
  EXPECT_LT(std::fabs(s.energy_error), 1e-6 * (s.initial_energy + s.box_work));
}

TEST(Dem, StopAndResumeIsBitForBit) {
  const Material mat = Glass(0.3);
  DemOptions o;
  o.restitution = 0.5;  // normal damping on; x_t = 0 and no global damping (see dem.h)
  o.steps = 400;
  State one = Dense(5);
  State two = one;
  RunDem(o, mat, one);
  o.steps = 200;
  RunDem(o, mat, two);
  const std::string path = (std::filesystem::temp_directory_path() / "jampack_test_dem_resume.jpk").string();
  WriteStateFile(two, path);
  two = ReadStateFile(path);
  std::filesystem::remove(path);
  RunDem(o, mat, two);
  ASSERT_EQ(one.packing.size(), two.packing.size());
  for (std::size_t i = 0; i < one.packing.size(); ++i) {
    ASSERT_EQ(one.packing.position[i], two.packing.position[i]) << i;
    ASSERT_EQ(one.velocity[i], two.velocity[i]) << i;
    ASSERT_EQ(one.angular_velocity[i], two.angular_velocity[i]) << i;
    ASSERT_EQ(one.rotation[i], two.rotation[i]) << i;
  }
  ASSERT_EQ(one.contacts.size(), two.contacts.size());
  EXPECT_GT(one.contacts.size(), 100u);
  for (std::size_t c = 0; c < one.contacts.size(); ++c) {
    EXPECT_EQ(one.contacts[c].i, two.contacts[c].i);
    EXPECT_EQ(one.contacts[c].j, two.contacts[c].j);
    EXPECT_EQ(one.contacts[c].shift, two.contacts[c].shift);
    EXPECT_EQ(one.contacts[c].normal_force, two.contacts[c].normal_force);
    EXPECT_EQ(one.contacts[c].tangential, two.contacts[c].tangential);
  }
}

// A snapshot taken by Reporter::OnCheckpoint in the middle of a run (servo, strain, friction,
// damping), written to a file, read back and resumed with DemOptions::resume ends in the
// uninterrupted run's state and energy ledger bit for bit; a snapshot of another run length, or
// a state without one, is refused.
TEST(Dem, CheckpointSnapshotResumesBitForBit) {
  const Material mat = Glass(0.3);
  DemOptions o;
  o.restitution = 0.6;
  o.tangential_damping = 0.5;
  o.global_damping = 1e3;
  o.time_step = 0.05 * RayleighTime(mat, 0.95 * kR);
  o.steps = 500;
  o.strain_rate = Vec3(-1, -1, 0) * (0.004 / (o.steps * o.time_step));
  o.servo.stress = Vec3(0, 0, 1e6);  // z follows a stress servo (its rate is carried too)
  o.servo.max_rate = 0.004 / (o.steps * o.time_step);
  const State start = Dense(7, 0.63, 0.2);
  State one = start;
  const DemSummary full = RunDem(o, mat, one);
  // Every step is a checkpoint; keep the one after step 237.
  struct Keep : Reporter {
    State snap;
    void OnCheckpoint(const State& s) override {
      if (s.meta["dem"]["resume"]["step"].get<long long>() == 237) snap = s;
    }
  } keep;
  DemOptions oc = o;
  oc.checkpoint_seconds = 1e-12;
  State ignored = start;
  const DemSummary with = RunDem(oc, mat, ignored, &keep);
  EXPECT_EQ(with.dissipated, full.dissipated);  // taking snapshots does not perturb the run
  EXPECT_EQ(ignored.packing.position, one.packing.position);
  ASSERT_EQ(keep.snap.packing.size(), start.packing.size());
  const std::string path = (std::filesystem::temp_directory_path() / "jampack_test_dem_snapshot.jpk").string();
  WriteStateFile(keep.snap, path);
  State two = ReadStateFile(path);
  std::filesystem::remove(path);
  DemOptions orr = o;
  orr.resume = true;
  const DemSummary rest = RunDem(orr, mat, two);
  EXPECT_EQ(rest.steps, full.steps);
  EXPECT_EQ(rest.time_step, full.time_step);
  EXPECT_EQ(rest.initial_energy, full.initial_energy);
  EXPECT_EQ(rest.dissipated, full.dissipated);
  EXPECT_EQ(rest.stiffness_change, full.stiffness_change);
  EXPECT_EQ(rest.box_work, full.box_work);
  EXPECT_EQ(rest.energy_error, full.energy_error);
  EXPECT_EQ(rest.max_overlap, full.max_overlap);
  EXPECT_EQ(rest.stress, full.stress);
  EXPECT_GT(full.dissipated, 0.0);
  EXPECT_NE(full.box_work, 0.0);
  EXPECT_EQ(one.packing.box.Lengths(), two.packing.box.Lengths());
  for (std::size_t i = 0; i < one.packing.size(); ++i) {
    ASSERT_EQ(one.packing.position[i], two.packing.position[i]) << i;
    ASSERT_EQ(one.velocity[i], two.velocity[i]) << i;
    ASSERT_EQ(one.angular_velocity[i], two.angular_velocity[i]) << i;
  }
  ASSERT_EQ(one.contacts.size(), two.contacts.size());
  EXPECT_GT(full.sliding_contacts, 0u);
  for (std::size_t c = 0; c < one.contacts.size(); ++c) {
    EXPECT_EQ(one.contacts[c].normal_force, two.contacts[c].normal_force);
    EXPECT_EQ(one.contacts[c].tangential, two.contacts[c].tangential);
  }
  EXPECT_EQ(one.meta["dem"], two.meta["dem"]);
  // A resume refuses what is not a snapshot of this run.
  State plain = start;
  ExpectThrowWith([&] { RunDem(orr, mat, plain); }, "not a snapshot of a DEM run");
  DemOptions longer = orr;
  longer.steps = 600;
  State again = keep.snap;
  ExpectThrowWith([&] { RunDem(longer, mat, again); }, "a run of 500 steps, not 600");
}

// The engine works on the grains in a spatial order of its own (stored in meta["dem"]["order"]
// and reused by a resumed run): the caller sees its own order everywhere (state, contacts with
// i < j sorted, frames), any valid stored order gives the same physics up to round-off, and an
// invalid one is replaced.
TEST(Dem, EngineOrderIsInternal) {
  const Material mat = Glass(0.3);
  DemOptions o;
  o.restitution = 0.7;
  o.steps = 300;
  const State start = Dense(6, 0.64, 0.2);
  const std::size_t n = start.packing.size();
  std::vector<std::vector<std::size_t>> orders(3);
  for (std::size_t k = 0; k < n; ++k) {
    orders[1].push_back(k);          // identity
    orders[2].push_back(n - 1 - k);  // reversed
  }
  std::vector<State> ends;
  for (int r = 0; r < 4; ++r) {
    State st = start;
    if (r == 1 || r == 2) st.meta["dem"] = {{"order", orders[r]}};
    if (r == 3) st.meta["dem"] = {{"order", std::vector<int>{0, 1, 2}}};  // not a permutation of the grains
    std::vector<Vec3> last_frame;
    o.on_frame = [&](const DemFrame& f) {
      last_frame = *f.position;
      return true;
    };
    RunDem(o, mat, st);
    ASSERT_EQ(last_frame.size(), n);
    for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(last_frame[i], st.packing.position[i]) << r << " " << i;
    ASSERT_TRUE(st.meta["dem"].contains("order"));
    const auto stored = st.meta["dem"]["order"].get<std::vector<std::size_t>>();
    ASSERT_EQ(stored.size(), n);
    if (r == 1 || r == 2) EXPECT_EQ(stored, orders[r]) << r;  // reused
    std::vector<std::size_t> sorted = stored;
    std::sort(sorted.begin(), sorted.end());
    for (std::size_t k = 0; k < n; ++k) ASSERT_EQ(sorted[k], k);
    for (std::size_t c = 0; c < st.contacts.size(); ++c) {
      ASSERT_LT(st.contacts[c].i, st.contacts[c].j);
      if (c > 0)
        ASSERT_TRUE(st.contacts[c - 1].i < st.contacts[c].i ||
                    (st.contacts[c - 1].i == st.contacts[c].i && st.contacts[c - 1].j < st.contacts[c].j));
    }
    ends.push_back(st);
  }
  EXPECT_GT(ends[0].contacts.size(), 100u);
  for (std::size_t r = 1; r < ends.size(); ++r) {
    for (std::size_t i = 0; i < n; ++i) {
      EXPECT_LT(ends[0].packing.box.MinimumImage(ends[r].packing.position[i] - ends[0].packing.position[i]).norm(),
                1e-9 * kR) << r << " " << i;
      EXPECT_LT((ends[r].velocity[i] - ends[0].velocity[i]).norm(), 1e-7 * (ends[0].velocity[i].norm() + 1e-3)) << r;
    }
    ASSERT_EQ(ends[r].contacts.size(), ends[0].contacts.size()) << r;
    for (std::size_t c = 0; c < ends[0].contacts.size(); ++c) {
      const Contact &a = ends[0].contacts[c], &b = ends[r].contacts[c];
      ASSERT_EQ(a.i, b.i);
      ASSERT_EQ(a.j, b.j);
      EXPECT_EQ(a.shift, b.shift);
      EXPECT_NEAR(a.normal_force, b.normal_force, 1e-7 * std::fabs(a.normal_force) + 1e-12);
      EXPECT_LT((a.tangential - b.tangential).norm(), 1e-6 * (a.tangential.norm() + 1e-3 * std::fabs(a.normal_force)));
    }
  }
}

// threads > 1 gathers every sum in the serial order: bit-identical to one thread (and so
// run to run), with friction, damping, global damping, a strain rate and list rebuilds.
TEST(Dem, ThreadsAreBitIdenticalToOneThread) {
  const Material mat = Glass(0.3);
  for (const bool strained : {false, true}) {
    DemOptions o;
    o.restitution = 0.7;
    o.tangential_damping = 0.5;
    o.global_damping = 2e3;
    o.time_step = 0.02 * RayleighTime(mat, 0.95 * kR);
    o.steps = 600;
    o.output_every = 150;
    if (strained) o.strain_rate = Vec3(-1, -1, -2) * (0.01 / (o.steps * o.time_step));
    const State start = Dense(3, 0.62, 0.2);
    std::vector<DemSummary> sums;
    std::vector<State> ends;
    std::vector<std::vector<double>> frames;
    for (const int threads : {1, 2, 2, 3}) {
      o.threads = threads;
      std::vector<double> fr;
      o.on_frame = [&](const DemFrame& f) {
        fr.insert(fr.end(), {f.kinetic, f.elastic, f.dissipated, f.max_tangential_ratio, double(f.contacts),
                             double(f.sliding_contacts), (*f.force)[7].x(), (*f.torque)[3].z()});
        return true;
      };
      State st = start;
      sums.push_back(RunDem(o, mat, st));
      ends.push_back(st);
      frames.push_back(fr);
    }
    EXPECT_GT(sums[0].contacts, 100u);
    EXPECT_GT(sums[0].sliding_contacts, 0u);
    for (std::size_t r = 1; r < sums.size(); ++r) {
      EXPECT_EQ(frames[r], frames[0]) << r;
      EXPECT_EQ(sums[r].dissipated, sums[0].dissipated);
      EXPECT_EQ(sums[r].stiffness_change, sums[0].stiffness_change);
      EXPECT_EQ(sums[r].box_work, sums[0].box_work);
      EXPECT_EQ(sums[r].energy_error, sums[0].energy_error);
      EXPECT_EQ(sums[r].max_overlap, sums[0].max_overlap);
      EXPECT_EQ(sums[r].stress, sums[0].stress);
      EXPECT_EQ(sums[r].neighbor_builds, sums[0].neighbor_builds);
      for (std::size_t i = 0; i < start.packing.size(); ++i) {
        ASSERT_EQ(ends[r].packing.position[i], ends[0].packing.position[i]) << r << " " << i;
        ASSERT_EQ(ends[r].velocity[i], ends[0].velocity[i]) << r << " " << i;
        ASSERT_EQ(ends[r].angular_velocity[i], ends[0].angular_velocity[i]) << r << " " << i;
      }
      ASSERT_EQ(ends[r].contacts.size(), ends[0].contacts.size());
      for (std::size_t c = 0; c < ends[0].contacts.size(); ++c) {
        EXPECT_EQ(ends[r].contacts[c].normal_force, ends[0].contacts[c].normal_force);
        EXPECT_EQ(ends[r].contacts[c].tangential, ends[0].contacts[c].tangential);
      }
    }
  }
}

TEST(Dem, BadInput) {
  const Material mat = Glass(0.3);
  State st = Pair(0.1, 0.0);
  DemOptions o;
  o.steps = 1;
  o.time_step = 0.31 * RayleighTime(mat, kR);
  ExpectThrowWith([&] { RunDem(o, mat, st); }, "stability bound");
  o.allow_unstable = true;
  EXPECT_NO_THROW(RunDem(o, mat, st));
  o = DemOptions{};
  o.restitution = 0.0;
  ExpectThrowWith([&] { RunDem(o, mat, st); }, "restitution");
  o.restitution = 1.5;
  ExpectThrowWith([&] { RunDem(o, mat, st); }, "restitution");
  o = DemOptions{};
  o.global_damping = -1.0;
  ExpectThrowWith([&] { RunDem(o, mat, st); }, "global damping");
  o = DemOptions{};
  o.servo.pressure = -1e5;  // a servo target of the wrong sign
  ExpectThrowWith([&] { RunDem(o, mat, st); }, "servo target pressure must be > 0");
  o = DemOptions{};
  o.servo.stress = Vec3(0, 0, -1e6);
  ExpectThrowWith([&] { RunDem(o, mat, st); }, "servo target stresses must be > 0");
  o.servo.stress = Vec3(0, 0, 1e6);
  ExpectThrowWith([&] { RunDem(o, mat, st); }, "maximum strain rate");
  o.servo.max_rate = 10.0;
  o.strain_rate = Vec3(0, 0, -1.0);
  ExpectThrowWith([&] { RunDem(o, mat, st); }, "cannot also have a strain rate");
  o = DemOptions{};
  o.time_step = -1.0;
  ExpectThrowWith([&] { RunDem(o, mat, st); }, "time step");
  o = DemOptions{};
  State bad = st;
  bad.velocity.pop_back();
  ExpectThrowWith([&] { RunDem(o, mat, bad); }, "invalid state");
  bad = st;
  bad.packing.radius[0] = -1.0;
  ExpectThrowWith([&] { RunDem(o, mat, bad); }, "invalid state");
  Material m2 = mat;
  m2.friction = -0.1;
  ExpectThrowWith([&] { RunDem(o, m2, st); }, "friction");
  // The state is untouched by a refused run.
  o.time_step = 1.0;
  const State before = st;
  ExpectThrowWith([&] { RunDem(o, mat, st); }, "Rayleigh");
  EXPECT_EQ(st.packing.position[0], before.packing.position[0]);
}

}  // namespace
}  // namespace jampack
