// The frictional quasi-static stage (soft/frictional.h):
//  - two spheres at fixed overlap, one rotated back and forth: the tangential force rises with
//    slope k_t R until mu F_n, slides there, retraces elastically on reversal and closes a
//    hysteresis loop; every value and the dissipated work equal the elastic-perfectly-plastic
//    recurrence to 1e-10 (and F_n, k_t the physics.md oracles);
//  - frictional compression of a random gas to 1e5 Pa: the target to 1e-6, force and torque
//    balance of every grain recomputed from State::contacts, |F_t| <= mu F_n (1 + 1e-12), the
//    virial pressure from the contacts (tangential included), dissipated work > 0;
//  - the uniaxial protocol: sigma_zz to 1e-6 with Lx, Ly bit for bit, balance and the cap;
//  - objectivity: a translation or a 90-degree rotation of the whole state (positions, history,
//    cell images) leaves the forces unchanged / rotated to 1e-12, and a further increment too;
//  - mu = 0: the same compression step as the frictionless protocol gives its pressure to 1e-10;
//  - a barely jammed packing loaded uniaxially: the re-references of cycling increments bring
//    every increment to balance at the first try (no retries), balance and the cap as above;
//  - checkpoints: a protocol resumed from a snapshot (through a state file) ends in the same bits
//    and counts as the uninterrupted run; snapshots of another target are refused;
//  - bad input (negative mu, a negative re-reference count, history of absent or non-touching pairs) throws a clear Error.
#include "jampack/soft/frictional.h"

#include "jampack/contact/material.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"
#include "jampack/io/state_file.h"
#include "jampack/soft/protocols.h"

#include "support/expect_error.h"

#include "support/bidisperse_gas.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace jampack {
namespace {

const double kR = 1e-4;  // [m]

FrictionalOptions Options(double mu) {
  FrictionalOptions o;
  o.material.friction = mu;
  o.force_tolerance = 1e-10;
  return o;
}

// Two equal glass spheres along x at total overlap delta = 1e-7 m (physics.md's oracle pair).
State TwoSpheres() {
  State st;
  const double L = 40 * kR, r0 = 2 * kR - 1e-7;
  st.packing.box = Box::Cubic(L);
  st.packing.radius = {kR, kR};
  st.packing.position = {Vec3(0.5 * L + 0.5 * r0, 0.5 * L, 0.5 * L), Vec3(0.5 * L - 0.5 * r0, 0.5 * L, 0.5 * L)};
  return st;
}

TEST(Frictional, TwoSpheresLoadSlideReverseHysteresis) {
  const double mu = 0.3;
  const FrictionalOptions o = Options(mu);
  State st = TwoSpheres();
  const double fn = 1.080766e-2, kt = 1.441022e5;  // physics.md §1 [N], [N/m]
  const double fcrit = mu * fn;
  const double dth = 0.1 * fcrit / (kt * kR);  // a tenth of the slip distance per step [rad]
  // Grain 0 rotated about z: its contact point moves by -R dtheta y, the spring on 0 by +k_t R dtheta y.
  std::vector<int> path;
  for (int k = 0; k < 30; ++k) path.push_back(1);
  for (int k = 0; k < 60; ++k) path.push_back(-1);
  for (int k = 0; k < 30; ++k) path.push_back(1);
  double f = 0.0, dissipated = 0.0, expect_dissipated = 0.0;
  double kt_exact = 0.0, fn_exact = 0.0, fmax = 0.0;
  int sliding_steps = 0;
  for (std::size_t k = 0; k < path.size(); ++k) {
    FrictionalMotion m;
    m.displacement.assign(2, Vec3::Zero());
    m.rotation = {Vec3(0, 0, path[k] * dth), Vec3::Zero()};
    m.equilibrate = false;
    const FrictionalSummary s = FrictionalIncrement(o, Mat3::Identity(), st, nullptr, &m);
    ASSERT_EQ(st.contacts.size(), 1u);
    const Contact& c = st.contacts[0];
    fn_exact = c.normal_force;
    if (k == 0) kt_exact = c.tangential.y() / (kR * dth);
    // The elastic-perfectly-plastic recurrence with the exact k_t of the first step.
    const double trial = f + path[k] * kt_exact * kR * dth;
    f = std::clamp(trial, -mu * fn_exact, mu * fn_exact);
    if (trial != f) {
      ++sliding_steps;
      expect_dissipated += mu * fn_exact * std::abs(trial - f) / kt_exact;
    }
    dissipated += s.dissipated;
    EXPECT_NEAR(c.tangential.y(), f, 1e-10 * fcrit) << "step " << k;
    EXPECT_EQ(c.tangential.x(), 0.0);
    EXPECT_EQ(c.tangential.z(), 0.0);
    EXPECT_LE(c.tangential.norm(), mu * c.normal_force * (1 + 1e-12));
    fmax = std::max(fmax, std::abs(c.tangential.y()));
  }
  EXPECT_NEAR(fn_exact / fn, 1.0, 1e-6);
  EXPECT_NEAR(kt_exact / kt, 1.0, 1e-6);
  EXPECT_NEAR(fmax / (mu * fn_exact), 1.0, 1e-12);  // the cap was reached
  EXPECT_EQ(sliding_steps, 20 + 40 + 10);           // 30 - 10, 60 - 20, 30 - 20
  EXPECT_GT(dissipated, 0.0);
  EXPECT_NEAR(dissipated / expect_dissipated, 1.0, 1e-10);
  // Back at theta = 0 on the upper branch: f = mu F_n - k_t R (20 dtheta)... = the recurrence.
  EXPECT_NEAR(st.contacts[0].tangential.y(), f, 1e-10 * fcrit);
  // The accumulated rotation is the sum of the increments (zero over the closed loop).
  EXPECT_NEAR(st.rotation[0].z(), 0.0, 1e-12 * 30 * dth);
}

// N random grains (radii R and 1.2 R) at phi = 0.55, relaxed frictionlessly below jamming: a gas.
State RandomGas(std::uint64_t seed, int n) {
  MinimizerSummary m;
  State st = testing_support::BidisperseGas(seed, n, kR, &m);
  EXPECT_EQ(m.termination, Termination::kConverged) << m.message;
  EXPECT_TRUE(m.unjammed);
  return st;
}

struct Balance {
  double force = 0.0, torque = 0.0, pressure = 0.0, mean_fn = 0.0, max_ratio = 0.0;
};
// Net force and torque per grain and the virial pressure, recomputed from State::contacts.
Balance FromContacts(const State& st, double mu) {
  const std::size_t n = st.packing.size();
  std::vector<Vec3> F(n, Vec3::Zero()), T(n, Vec3::Zero());
  Balance b;
  double w = 0.0;
  for (const Contact& c : st.contacts) {
    // d from j's image to i: x_i - (x_j + h s).
    const Vec3 d = st.packing.position[c.i] - (st.packing.position[c.j] + st.packing.box.h() * c.shift);
    const Vec3 nn = d.normalized();
    const Vec3 f = c.normal_force * nn + c.tangential;
    F[c.i] += f;
    F[c.j] -= f;
    T[c.i] += (-st.packing.radius[c.i] * nn).cross(c.tangential);
    T[c.j] += (st.packing.radius[c.j] * nn).cross(-c.tangential);
    w += f.dot(d);
    b.mean_fn += c.normal_force;
    if (mu > 0) b.max_ratio = std::max(b.max_ratio, c.tangential.norm() / (mu * c.normal_force));
  }
  b.mean_fn /= double(st.contacts.size());
  for (std::size_t i = 0; i < n; ++i) {
    b.force = std::max(b.force, F[i].norm() / b.mean_fn);
    b.torque = std::max(b.torque, T[i].norm() / (st.packing.radius[i] * b.mean_fn));
  }
  b.pressure = w / (3.0 * st.packing.box.Volume());
  return b;
}

// A jammed frictionless packing at 1e5 Pa (150 grains, bidisperse), then compressed with
// friction mu = 0.3 to 3e5 Pa: the tangential springs load from zero.
const State& CompressedFrictional() {
  static const State st = [] {
    State s = RandomGas(11, 150);
    CompressToPressureOptions c;
    c.target_pressure = 1e5;
    c.max_step = 0.01;
    const CompressionSummary cs = CompressToPressure(c, s);
    EXPECT_EQ(cs.termination, Termination::kConverged) << cs.message;
    const FrictionalOptions o = Options(0.3);
    const FrictionalSummary r = FrictionalCompressToPressure(o, 3e5, 1e-6, 0.005, s);
    std::printf("  %s\n", r.BriefReport().c_str());
    EXPECT_EQ(r.termination, Termination::kConverged) << r.message;
    EXPECT_NEAR(r.report.pressure / 3e5, 1.0, 1e-6);
    EXPECT_GT(r.dissipated, 0.0);
    EXPECT_GE(r.increments, 2);
    return s;
  }();
  return st;
}

TEST(Frictional, CompressionToPressureIsInEquilibriumWithinTheCap) {
  const State& st = CompressedFrictional();
  const FrictionalReport rep = FrictionalForces(Options(0.3), st);
  const Balance b = FromContacts(st, 0.3);
  std::printf("  Z = %.4f, Z' = %.4f (%zu rattlers), %zu contacts, %zu sliding, residual %.2e / %.2e, max |Ft|/(mu Fn) %.6f\n",
              rep.z, rep.z_nonrattler, rep.rattlers, rep.contacts, rep.sliding, b.force, b.torque, b.max_ratio);
  EXPECT_NEAR(rep.pressure / 3e5, 1.0, 1e-6);
  EXPECT_NEAR(b.pressure / rep.pressure, 1.0, 1e-12);
  EXPECT_LT(b.force, 1e-9);
  EXPECT_LT(b.torque, 1e-9);
  EXPECT_LE(b.max_ratio, 1.0 + 1e-12);
  EXPECT_EQ(rep.contacts, st.contacts.size());
  // Friction is mobilised: some contacts at the cap, the springs loaded.
  EXPECT_GT(rep.sliding, 0u);
  EXPECT_LT(rep.sliding, rep.contacts);
  EXPECT_GT(rep.elastic_tangential, 0.0);
  EXPECT_NEAR(b.max_ratio, 1.0, 1e-9);
  // Torque balance with lever arms R_i (the DEM's --lever radius; its default is LAMMPS's R - delta/2) leaves an antisymmetric
  // stress of order (delta / R) (F_t / F_n) p: here ~2e-6 p.
  EXPECT_LT((rep.stress - rep.stress.transpose()).norm(), 1e-4 * rep.pressure);
}

// Checkpoint and resume (FrictionalOptions::checkpoint_seconds, resume). Snapshots after every
// committed increment change nothing in the run; a run resumed from a middle snapshot, read back
// from a state file, ends in the same bits as the uninterrupted one (positions, rotations, box,
// every contact's spring and normal force) with the same counts; a snapshot of another target,
// or a state without one, is refused.
struct SnapshotRecorder : Reporter {
  std::vector<State> snaps;
  void OnCheckpoint(const State& s) override { snaps.push_back(s); }
};

void ExpectSameBits(const State& a, const State& b) {
  ASSERT_EQ(a.packing.size(), b.packing.size());
  EXPECT_TRUE(a.packing.box.h() == b.packing.box.h());
  EXPECT_TRUE(a.packing.position == b.packing.position);
  EXPECT_TRUE(a.rotation == b.rotation);
  ASSERT_EQ(a.contacts.size(), b.contacts.size());
  for (std::size_t c = 0; c < a.contacts.size(); ++c) {
    EXPECT_EQ(a.contacts[c].i, b.contacts[c].i);
    EXPECT_EQ(a.contacts[c].j, b.contacts[c].j);
    EXPECT_TRUE(a.contacts[c].shift == b.contacts[c].shift);
    EXPECT_EQ(a.contacts[c].normal_force, b.contacts[c].normal_force) << c;
    EXPECT_TRUE(a.contacts[c].tangential == b.contacts[c].tangential) << c;
  }
}

void ExpectSameCounts(const FrictionalSummary& a, const FrictionalSummary& b) {
  EXPECT_EQ(a.termination, b.termination);
  EXPECT_EQ(a.increments, b.increments);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.refreezes, b.refreezes);
  EXPECT_EQ(a.rereferences, b.rereferences);
  EXPECT_EQ(a.retries, b.retries);
  EXPECT_EQ(a.dissipated, b.dissipated);
  EXPECT_EQ(a.report.pressure, b.report.pressure);
  EXPECT_EQ(a.report.phi, b.report.phi);
  EXPECT_EQ(a.report.contacts, b.report.contacts);
}

State ThroughFile(const State& s, const std::string& name) {
  const std::string path = ::testing::TempDir() + name;
  WriteStateFile(s, path);
  State r = ReadStateFile(path);
  std::remove(path.c_str());
  return r;
}

TEST(Frictional, CheckpointedProtocolsResumeBitForBit) {
  const State base = CompressedFrictional();
  using Run = std::function<FrictionalSummary(const FrictionalOptions&, State&, Reporter*)>;
  const std::vector<std::pair<const char*, Run>> runs = {
      {"pressure", [](const FrictionalOptions& o, State& s, Reporter* r) {
         return FrictionalCompressToPressure(o, 6e5, 1e-6, 0.01, s, r);
       }},
      {"phi", [](const FrictionalOptions& o, State& s, Reporter* r) {
         return FrictionalCompressToPhi(o, s.packing.PackingFraction() + 0.002, 5e-4, s, r);
       }}};
  for (const auto& [name, run] : runs) {
    SCOPED_TRACE(name);
    FrictionalOptions o = Options(0.3);
    State a = base;
    const FrictionalSummary sa = run(o, a, nullptr);
    ASSERT_EQ(sa.termination, Termination::kConverged) << sa.message;
    ASSERT_GE(sa.increments, 3) << name;
    // The same run with a snapshot after every increment: unchanged.
    o.checkpoint_seconds = 1e-12;
    SnapshotRecorder rec;
    State b = base;
    const FrictionalSummary sb = run(o, b, &rec);
    ExpectSameBits(a, b);
    ExpectSameCounts(sa, sb);
    ASSERT_EQ(static_cast<std::int64_t>(rec.snaps.size()), sa.increments);
    // Resumed from the second snapshot, read back from a file (only the target `phi` is computed
    // from the state: the phi protocol resumes from the snapshot's own start and steps).
    FrictionalOptions resume = Options(0.3);
    resume.resume = true;
    State c = ThroughFile(rec.snaps[1], "frictional_snapshot.jpk");
    FrictionalSummary sc;
    if (std::string(name) == "phi")
      sc = FrictionalCompressToPhi(resume, base.packing.PackingFraction() + 0.002, 5e-4, c);
    else
      sc = run(resume, c, nullptr);
    ExpectSameBits(a, c);
    ExpectSameCounts(sa, sc);
    EXPECT_FALSE(c.meta.contains("frictional_protocol"));  // the snapshot does not stay in the result
  }
  // Refused: another target, a state without a snapshot.
  FrictionalOptions o = Options(0.3);
  o.checkpoint_seconds = 1e-12;
  SnapshotRecorder rec;
  State s = base;
  ASSERT_EQ(FrictionalCompressToPressure(o, 6e5, 1e-6, 0.002, s, &rec).termination, Termination::kConverged);
  ASSERT_FALSE(rec.snaps.empty());
  FrictionalOptions resume = Options(0.3);
  resume.resume = true;
  testing_support::ExpectThrowWith([&] { State t = rec.snaps[0]; FrictionalCompressToPressure(resume, 7e5, 1e-6, 0.002, t); },
                                   "another protocol, target or set of options");
  testing_support::ExpectThrowWith([&] { State t = rec.snaps[0]; FrictionalCompressToSigmaZz(resume, 6e5, 1e-6, 0.002, t); },
                                   "another protocol");
  testing_support::ExpectThrowWith([&] { State t = base; FrictionalCompressToPressure(resume, 6e5, 1e-6, 0.002, t); },
                                   "holds no protocol snapshot");
  FrictionalOptions bad = Options(0.3);
  bad.checkpoint_seconds = -1.0;
  testing_support::ExpectThrowWith([&] { State t = base; FrictionalCompressToPressure(bad, 6e5, 1e-6, 0.002, t); },
                                   "checkpoint interval");
}

// The paper's protocol quasi-statically: sigma_zz raised from the compressed state by straining
// Lz only. Lx, Ly and the tilts keep their bits; sigma_zz reaches the target; every grain is in
// force and torque balance; the Coulomb bound holds; the lateral stress stays below sigma_zz.
TEST(Frictional, UniaxialCompressionToSigmaZz) {
  State st = CompressedFrictional();
  const Mat3 h0 = st.packing.box.h();
  const double target = 1.5 * FrictionalForces(Options(0.3), st).stress(2, 2);
  const FrictionalSummary r = FrictionalCompressToSigmaZz(Options(0.3), target, 1e-6, 0.005, st);
  std::printf("  %s\n", r.BriefReport().c_str());
  ASSERT_EQ(r.termination, Termination::kConverged) << r.message;
  const Mat3 h = st.packing.box.h();
  EXPECT_EQ(h(0, 0), h0(0, 0));
  EXPECT_EQ(h(1, 1), h0(1, 1));
  EXPECT_EQ(h(0, 1), h0(0, 1));
  EXPECT_LT(h(2, 2), h0(2, 2));
  const FrictionalReport rep = FrictionalForces(Options(0.3), st);
  EXPECT_NEAR(rep.stress(2, 2) / target, 1.0, 1e-6);
  EXPECT_LT(rep.stress(0, 0), rep.stress(2, 2));
  EXPECT_LT(rep.stress(1, 1), rep.stress(2, 2));
  const Balance b = FromContacts(st, 0.3);
  EXPECT_LT(b.force, 1e-9);
  EXPECT_LT(b.torque, 1e-9);
  EXPECT_LE(b.max_ratio, 1.0 + 1e-12);
  EXPECT_GT(r.dissipated, 0.0);
}

TEST(Frictional, TranslationAndRotationAreObjective) {
  const FrictionalOptions o = Options(0.3);
  const State& st = CompressedFrictional();
  const FrictionalReport r0 = FrictionalForces(o, st);
  const double L = st.packing.box.h()(0, 0);
  // Translation (wrapped back into the cell; the contacts' images follow).
  State tr = st;
  const Vec3 t(0.31 * L, 0.17 * L, 0.73 * L);
  for (Vec3& x : tr.packing.position) x = tr.packing.box.Wrap(x + t);
  for (Contact& c : tr.contacts) {
    const Vec3 raw = tr.packing.position[c.i] - tr.packing.position[c.j];
    const Vec3 d = tr.packing.box.MinimumImage(raw);
    const Vec3 s = tr.packing.box.h_inv() * (raw - d);
    for (int k = 0; k < 3; ++k) c.shift[k] = std::round(s[k]) + 0.0;
  }
  const FrictionalReport r1 = FrictionalForces(o, tr);
  EXPECT_NEAR(r1.pressure / r0.pressure, 1.0, 1e-12);
  EXPECT_NEAR(r1.elastic_tangential / r0.elastic_tangential, 1.0, 1e-12);
  EXPECT_EQ(r1.contacts, r0.contacts);
  // 90 degrees about z: (x, y, z) -> (-y, x, z); the springs rotate with the grains.
  Mat3 Q;
  Q << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  State rot = st;
  for (Vec3& x : rot.packing.position) x = rot.packing.box.Wrap(Q * x);
  for (Contact& c : rot.contacts) {
    c.tangential = Q * c.tangential;
    const Vec3 raw = rot.packing.position[c.i] - rot.packing.position[c.j];
    const Vec3 d = rot.packing.box.MinimumImage(raw);
    const Vec3 s = rot.packing.box.h_inv() * (raw - d);
    for (int k = 0; k < 3; ++k) c.shift[k] = std::round(s[k]) + 0.0;
  }
  const FrictionalReport r2 = FrictionalForces(o, rot);
  EXPECT_NEAR(r2.pressure / r0.pressure, 1.0, 1e-12);
  EXPECT_LT((r2.stress - Q * r0.stress * Q.transpose()).norm(), 1e-12 * r0.pressure);
  EXPECT_NEAR(r2.elastic_tangential / r0.elastic_tangential, 1.0, 1e-12);
  // A further compression increment of each: the same equilibrium, rotated.
  State a = st, b = rot;
  const Mat3 F = Mat3::Identity() * std::cbrt(1.0 / 1.0005);
  const FrictionalSummary sa = FrictionalIncrement(o, F, a), sb = FrictionalIncrement(o, F, b);
  ASSERT_EQ(sa.termination, Termination::kConverged) << sa.message;
  ASSERT_EQ(sb.termination, Termination::kConverged) << sb.message;
  std::printf("  increment: p %.12g vs %.12g Pa, %lld vs %lld FIRE steps\n", sa.report.pressure, sb.report.pressure,
              static_cast<long long>(sa.iterations), static_cast<long long>(sb.iterations));
  EXPECT_NEAR(sb.report.pressure / sa.report.pressure, 1.0, 1e-8);
  EXPECT_LT((sb.report.stress - Q * sa.report.stress * Q.transpose()).norm(), 1e-7 * sa.report.pressure);
}

TEST(Frictional, FrictionlessLimitEqualsTheSoftStage) {
  // A frictionless packing at 1e5 Pa, then one compression step by both stages.
  State st;
  {
    st = RandomGas(5, 120);
    CompressToPressureOptions c;
    c.target_pressure = 1e5;
    c.max_step = 0.01;
    const CompressionSummary s = CompressToPressure(c, st);
    ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  }
  const double phi = st.packing.PackingFraction(), target = phi + 1e-4;
  State a = st, b = st;
  CompressToPhiOptions c;
  c.target_phi = target;
  c.max_step = 1e-4;
  const CompressionSummary sa = CompressToPhi(c, a);
  ASSERT_EQ(sa.termination, Termination::kConverged) << sa.message;
  FrictionalOptions o = Options(0.0);
  o.force_tolerance = 1e-11;
  const FrictionalSummary sb = FrictionalCompressToPhi(o, target, 1e-4, b);
  ASSERT_EQ(sb.termination, Termination::kConverged) << sb.message;
  std::printf("  frictionless %.14g Pa, frictional mu = 0 %.14g Pa\n", sa.pressure, sb.report.pressure);
  EXPECT_NEAR(sb.report.pressure / sa.pressure, 1.0, 1e-10);
  EXPECT_EQ(sb.report.contacts, sa.contacts);
  EXPECT_EQ(sb.report.elastic_tangential, 0.0);
  for (const Contact& k : b.contacts) EXPECT_EQ(k.tangential.norm(), 0.0);
  for (const Vec3& r : b.rotation) EXPECT_EQ(r.norm(), 0.0);
}

struct LoopResult {
  double work = 0.0, half_work = 0.0, du = 0.0, dissipated = 0.0, p_max = 0.0;
};
// Compress by 1e-3 in phi in 10 increments and expand back: the box's work on the grains,
// W = -sum (p_k + p_k+1)/2 (V_k+1 - V_k) (trapezoid), against the change of elastic energy.
LoopResult StrainLoop(State st, double mu) {
  const FrictionalOptions o = Options(mu);
  FrictionalReport r = FrictionalForces(o, st);
  const double u0 = r.elastic_normal + r.elastic_tangential;
  LoopResult out;
  const double phi0 = st.packing.PackingFraction();
  std::vector<double> phis;
  for (int k = 1; k <= 10; ++k) phis.push_back(phi0 + 1e-4 * k);
  for (int k = 9; k >= 0; --k) phis.push_back(phi0 + 1e-4 * k);
  double phi = phi0, p = r.pressure, V = st.packing.box.Volume();
  for (std::size_t k = 0; k < phis.size(); ++k) {
    const FrictionalSummary s = FrictionalIncrement(o, Mat3::Identity() * std::cbrt(phi / phis[k]), st);
    EXPECT_EQ(s.termination, Termination::kConverged) << s.message;
    EXPECT_GE(s.dissipated, 0.0);
    const double V1 = st.packing.box.Volume();
    out.work -= 0.5 * (p + s.report.pressure) * (V1 - V);
    if (k == 9) out.half_work = out.work;
    out.dissipated += s.dissipated;
    p = s.report.pressure;
    out.p_max = std::max(out.p_max, p);
    V = V1;
    phi = phis[k];
    r = s.report;
  }
  out.du = r.elastic_normal + r.elastic_tangential - u0;
  std::printf("  mu = %g loop: W = %.6g J (compression half %.6g J), dU = %.6g J, W - dU = %.6g J, sliding work %.6g J, p_max %.6g Pa\n",
              mu, out.work, out.half_work, out.du, out.work - out.du, out.dissipated, out.p_max);
  return out;
}

TEST(Frictional, ClosedStrainLoopDissipates) {
  // Without friction the loop is reversible: W = dU up to the trapezoid's error.
  State frictionless = CompressedFrictional();
  for (Contact& c : frictionless.contacts) c.tangential.setZero();
  ASSERT_EQ(FrictionalIncrement(Options(0.0), Mat3::Identity(), frictionless).termination, Termination::kConverged);
  const LoopResult a = StrainLoop(frictionless, 0.0);
  EXPECT_EQ(a.dissipated, 0.0);
  EXPECT_LT(std::abs(a.du), 1e-12 * a.half_work);        // back to the same state
  EXPECT_LT(std::abs(a.work - a.du), 1e-3 * a.half_work);  // measured 4.3e-4 (trapezoid, 10 steps)
  // With friction the box does net work that is not stored (second law): W - dU > 0, and the
  // sliding work is positive.
  const LoopResult b = StrainLoop(CompressedFrictional(), 0.3);
  EXPECT_GT(b.dissipated, 0.0);
  // (measured W - dU = 2.0e-9 J, 4.4 times the reversible loop's quadrature error 4.5e-10 J; the
  // sliding work 2.9e-9 J counts mu F_n times the slip of each increment, an upper estimate.)
  EXPECT_GT(b.work - b.du, 2.0 * std::abs(a.work - a.du));
  EXPECT_GT(b.dissipated, b.work - b.du);
}

// Loading a barely jammed packing: a gas (100 grains) compressed with mu = 0.3 through jamming to
// 1e4 Pa, then uniaxially to sigma_zz = 1e5 Pa. The first increments rearrange the fragile
// network, where the slip-set fixed point cycles (measured on the CLI's N = 100 seed-1 packing
// without re-references: 124 s, the budget exhausted and increments retaken; with them 0.16 s).
// With the re-references (the default) every increment converges at the first try, and the end
// state is a force- and torque-balanced equilibrium within the cap at the target.
TEST(Frictional, MarginalLoadingConvergesByReReferencing) {
  State st = RandomGas(1, 100);
  const FrictionalOptions o = Options(0.3);
  const FrictionalSummary jam = FrictionalCompressToPressure(o, 1e4, 1e-6, 0.005, st);
  std::printf("  %s\n", jam.BriefReport().c_str());
  ASSERT_EQ(jam.termination, Termination::kConverged) << jam.message;
  const FrictionalSummary r = FrictionalCompressToSigmaZz(o, 1e5, 1e-6, 0.005, st);
  std::printf("  %s; %lld refreezes, %lld re-references, %lld retries\n", r.BriefReport().c_str(),
              static_cast<long long>(r.refreezes), static_cast<long long>(r.rereferences),
              static_cast<long long>(r.retries));
  ASSERT_EQ(r.termination, Termination::kConverged) << r.message;
  EXPECT_GT(r.rereferences, 0);
  EXPECT_EQ(r.retries, 0);
  EXPECT_NEAR(FrictionalForces(o, st).stress(2, 2) / 1e5, 1.0, 1e-6);
  const Balance b = FromContacts(st, 0.3);
  EXPECT_LT(b.force, 1e-9);
  EXPECT_LT(b.torque, 1e-9);
  EXPECT_LE(b.max_ratio, 1.0 + 1e-12);
  EXPECT_GT(r.dissipated, 0.0);
}

TEST(Frictional, BadInputThrowsClearly) {
  FrictionalOptions o = Options(-0.1);
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("friction"), std::string::npos) << why;
  o = Options(0.3);
  o.rereference_after = -1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("re-reference"), std::string::npos) << why;
  o = Options(0.3);
  State st = TwoSpheres();
  Contact c;
  c.i = 0;
  c.j = 5;
  st.contacts = {c};
  testing_support::ExpectThrowWith([&] { FrictionalForces(o, st); }, "invalid particles 0 and 5");
  st.contacts[0].j = 1;
  st.packing.position[1].x() -= 1e-5;  // 0.1 R apart
  testing_support::ExpectThrowWith([&] { FrictionalForces(o, st); }, "do not touch");
  testing_support::ExpectThrowWith([&] { FrictionalCompressToPressure(o, -1.0, 1e-6, 1e-3, st); }, "target pressure");
}

}  // namespace
}  // namespace jampack
