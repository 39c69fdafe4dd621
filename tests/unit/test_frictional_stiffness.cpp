// The frictional stiffness matrix (stiffness/frictional_stiffness.h), against oracles that
// physics and mathematics fix:
//  - finite differences: every column of K (6N x 6N, translations and R theta) equals the
//    central finite-difference derivative of the quasi-static stage's own forces and torques
//    (FrictionalGrainForces, live law, fixed history) on a 150-grain packing with loaded springs
//    (all sticking), to 1e-7 of the matrix's largest entry; a sliding contact matches the
//    one-sided derivative on the loading branch (Richardson-extrapolated) to 1e-7;
//  - the mu -> 0 limit: on a frictionless packing the matrix is the frictionless Hessian to
//    1e-12 and C the frictionless moduli to 1e-10;
//  - brute force: strains of +-1e-7 applied to a frictional packing (mu = 1, no contact slides)
//    and re-equilibrated by FrictionalIncrement give the stress change C e of the matrix route
//    within 1e-4 for the three normal strains and the three simple shears (with the rotation
//    term W sigma - sigma W of the upper-triangular simple shear), hence K and every shear
//    modulus;
//  - the stability spectrum (LowestFrictionalModes): at mu = 0 the frictionless Hessian's lowest
//    modes to 1e-10; with sliding contacts the Lanczos eigenvalues of the symmetric part equal
//    its dense spectrum to 1e-9 of the mean diagonal, and the verdict is moduli's stability test;
//    all sticking, the moduli's factor (one grain pinned) reused gives the same eigenvalues to
//    1e-10, and a factor of another matrix is refused;
//  - free spins: a grain with two contacts (a two-force member) turns about the line through its
//    contact points (to 1e-10) at zero work, with force, stress and strain force below the
//    pre-stress scale F_n / (k_n r): the motion the assembler pins;
//  - solvers: on a packing with sliding contacts (K not symmetric) the default GMRES,
//    preconditioned by the CHOLMOD factor of the symmetric part, gives the moduli of UMFPACK's
//    and of a dense LU to 1e-9;
//  - physics: with sticking springs G/K is above the frictionless value of the same packing;
//  - the DEM: a pure shear of 1e-5 applied by the DEM's box (slow rate, damped relaxation, the
//    affine flow loading the springs: DemOptions::affine_tangential) changes the shear stress
//    by the matrix's C e within 3 %.
#include "jampack/stiffness/frictional_stiffness.h"

#include "jampack/contact/material.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"
#include "jampack/dem/dem.h"
#include "jampack/soft/minimizer.h"
#include "jampack/soft/protocols.h"
#include "jampack/stiffness/hessian.h"
#include "jampack/stiffness/modes.h"

#include "support/bidisperse_gas.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace jampack {
namespace {

const double kR = 1e-4;  // [m]

FrictionalOptions Law(double mu) {
  FrictionalOptions o;
  o.material.friction = mu;
  o.force_tolerance = 1e-11;
  return o;
}

State RandomGas(std::uint64_t seed, int n) {
  MinimizerSummary m;
  State st = testing_support::BidisperseGas(seed, n, kR, &m);
  EXPECT_EQ(m.termination, Termination::kConverged) << m.message;
  return st;
}

// A frictionless jammed packing at 1e5 Pa (150 grains).
const State& Frictionless() {
  static const State st = [] {
    State s = RandomGas(11, 150);
    CompressToPressureOptions c;
    c.target_pressure = 1e5;
    c.max_step = 0.01;
    const CompressionSummary cs = CompressToPressure(c, s);
    EXPECT_EQ(cs.termination, Termination::kConverged) << cs.message;
    return s;
  }();
  return st;
}

// The same compressed with mu = 0.3 to 3e5 Pa: springs loaded from zero, some at the cap.
const State& Frictional() {
  static const State st = [] {
    State s = Frictionless();
    const FrictionalSummary r = FrictionalCompressToPressure(Law(0.3), 3e5, 1e-6, 0.005, s);
    EXPECT_EQ(r.termination, Termination::kConverged) << r.message;
    EXPECT_GT(r.report.sliding, 0u);
    return s;
  }();
  return st;
}

// Generalised forces (F_i, T_i / R_i) of a motion q = (x, R theta) given as a dof vector.
Eigen::VectorXd Forces(const FrictionalOptions& law, const State& st, const FrictionalStiffnessSystem& sys,
                       const Eigen::VectorXd& q) {
  const std::size_t n = st.packing.size();
  FrictionalMotion m;
  m.displacement.assign(n, Vec3::Zero());
  m.rotation.assign(n, Vec3::Zero());
  for (std::size_t i = 0; i < n; ++i) {
    if (sys.translation_dof[i] >= 0) m.displacement[i] = q.segment<3>(sys.translation_dof[i]);
    if (sys.rotation_dof[i] >= 0) m.rotation[i] = q.segment<3>(sys.rotation_dof[i]) / st.packing.radius[i];
  }
  const GrainForces g = FrictionalGrainForces(law, st, Mat3::Identity(), m);
  Eigen::VectorXd f = Eigen::VectorXd::Zero(q.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (sys.translation_dof[i] >= 0) f.segment<3>(sys.translation_dof[i]) = g.force[i];
    if (sys.rotation_dof[i] >= 0) f.segment<3>(sys.rotation_dof[i]) = g.torque[i] / st.packing.radius[i];
  }
  return f;
}

FrictionalStiffnessSystem AllDofs(const FrictionalOptions& law, const State& st) {
  FrictionalStiffnessOptions so;
  so.friction = law.material.friction;
  so.min_contacts = 0;
  so.pin_one_particle = false;
  return AssembleFrictionalStiffness(FrictionalContacts(law, st), st.packing.size(), so);
}

TEST(FrictionalStiffness, EveryColumnIsTheFiniteDifferenceOfTheStageForces) {
  // The mu = 0.3 springs evaluated with mu = 10: every contact sticks, every spring is loaded.
  const State& st = Frictional();
  const FrictionalOptions law = Law(10.0);
  const FrictionalStiffnessSystem sys = AllDofs(law, st);
  ASSERT_TRUE(sys.rotations);
  EXPECT_EQ(sys.sliding, 0u);
  const Eigen::MatrixXd k = Eigen::MatrixXd(sys.stiffness);
  const double kmax = k.cwiseAbs().maxCoeff();
  // Central differences extrapolated from h and h/2 (error O(h^4)), h = 1e-5 R or 0.1 of the
  // smallest overlap at the grain (Hertz is not smooth at delta = 0); grains of pairs within
  // 1e-2 <delta> of touching (closed or open: a contact that
  // has just formed, or is about to) are left out of the comparison: there the law switches.
  const std::size_t n = st.packing.size();
  const std::vector<FrictionalContact> fc = FrictionalContacts(law, st);
  double mean_overlap = 0.0;
  for (const FrictionalContact& c : fc) mean_overlap += st.packing.radius[c.i] + st.packing.radius[c.j] - c.branch.norm();
  mean_overlap /= double(fc.size());
  std::vector<double> step(n, 1e-5 * kR);
  std::vector<char> marginal(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      const double delta = st.packing.radius[i] + st.packing.radius[j] -
                           st.packing.box.MinimumImage(st.packing.position[i] - st.packing.position[j]).norm();
      if (std::abs(delta) < 1e-2 * mean_overlap) marginal[i] = marginal[j] = 1;
      if (delta > 0.0)
        for (std::size_t g : {i, j}) step[g] = std::min(step[g], 0.1 * delta);
    }
  std::vector<double> dof_step(sys.dofs(), 0.0);
  for (std::size_t g = 0; g < n; ++g)
    for (int k = 0; k < 3; ++k) {
      const double h = marginal[g] ? 0.0 : step[g];
      if (sys.translation_dof[g] >= 0) dof_step[sys.translation_dof[g] + k] = h;
      if (sys.rotation_dof[g] >= 0) dof_step[sys.rotation_dof[g] + k] = h;
    }
  std::size_t n_marginal = 0;
  for (char m : marginal) n_marginal += m;
  double worst = 0.0;
  const Eigen::Index dofs = Eigen::Index(sys.dofs());
  for (Eigen::Index c = 0; c < dofs; ++c) {
    const double h = dof_step[c];
    if (h == 0.0) continue;
    auto central = [&](double hh) {
      Eigen::VectorXd q = Eigen::VectorXd::Zero(dofs);
      q[c] = hh;
      const Eigen::VectorXd fp = Forces(law, st, sys, q);
      q[c] = -hh;
      return Eigen::VectorXd(-(fp - Forces(law, st, sys, q)) / (2.0 * hh));
    };
    Eigen::VectorXd fd = (4.0 * central(0.5 * h) - central(h)) / 3.0 - k.col(c);
    for (Eigen::Index r = 0; r < dofs; ++r)
      if (dof_step[r] == 0.0) fd[r] = 0.0;
    worst = std::max(worst, fd.cwiseAbs().maxCoeff() / kmax);
  }
  EXPECT_LE(n_marginal, n / 10);
  const double asym = (k - k.transpose()).cwiseAbs().maxCoeff() / kmax;
  std::printf("  %lld dofs (%zu marginal grains left out), max |K - FD| / max |K| = %.3e; max |K - K^T| / max |K| = %.3e\n",
              static_cast<long long>(dofs), n_marginal, worst, asym);
  EXPECT_LT(worst, 1e-7);
  // The loaded springs make K non-symmetric (the geometric terms), slightly.
  EXPECT_GT(asym, 1e-12);
  EXPECT_LT(asym, 1e-2);
}

TEST(FrictionalStiffness, SlidingContactFollowsTheLoadingBranch) {
  // Two glass spheres along x at delta = 1e-6 m near the origin (small coordinates: little
  // round-off in the differences), grain 0 turned about z until the contact slides.
  const double mu = 0.3, overlap = 1e-6;
  const FrictionalOptions law = Law(mu);
  State st;
  const double L = 40 * kR, r0 = 2 * kR - overlap, c0 = 1e-6;
  st.packing.box = Box::Cubic(L);
  st.packing.radius = {kR, kR};
  st.packing.position = {Vec3(c0 + r0, c0, c0), Vec3(c0, c0, c0)};
  FrictionalMotion turn;
  turn.rotation = {Vec3(0, 0, 4e-3), Vec3::Zero()};
  turn.equilibrate = false;
  FrictionalIncrement(law, Mat3::Identity(), st, nullptr, &turn);
  const FrictionalStiffnessSystem sys = AllDofs(law, st);
  ASSERT_EQ(sys.sliding, 1u);
  const Eigen::MatrixXd k = Eigen::MatrixXd(sys.stiffness);
  const double kmax = k.cwiseAbs().maxCoeff();
  const Vec3 s = st.contacts[0].tangential.normalized();  // slip direction (force on 0)
  // Loading directions: grain 0 moved against its spring (the trial force grows along s), alone,
  // with a transverse part, with a spin; and opened along the normal (the cap shrinks).
  std::vector<Eigen::VectorXd> dirs;
  auto dir = [&](const Vec3& dx0, const Vec3& dq0) {
    Eigen::VectorXd v = Eigen::VectorXd::Zero(12);
    v.segment<3>(0) = dx0;
    v.segment<3>(3) = dq0;
    dirs.push_back(v.normalized());
  };
  dir(-s, Vec3::Zero());
  dir(-s + 0.3 * Vec3::UnitZ(), Vec3::Zero());
  dir(-s, 0.2 * Vec3::UnitY());
  dir(Vec3::UnitX(), Vec3::Zero());
  dir(Vec3::UnitX() - 0.5 * s, Vec3::Zero());
  for (const Eigen::VectorXd& v : dirs) {
    // One-sided on the loading branch: the quadratic through h, 2h, 3h, its slope at 0 (not
    // from q = 0 itself: the wrapped committed positions leave |F_t| a few 1e-11 below the cap
    // there), at two steps.
    auto one_sided = [&](double rel) {
      const double h = rel * overlap;
      const Eigen::VectorXd f1 = Forces(law, st, sys, h * v), f2 = Forces(law, st, sys, 2.0 * h * v),
                            f3 = Forces(law, st, sys, 3.0 * h * v);
      return Eigen::VectorXd(-(-5.0 * f1 + 8.0 * f2 - 3.0 * f3) / (2.0 * h));
    };
    const double coarse = (one_sided(1e-5) - k * v).cwiseAbs().maxCoeff() / kmax;
    const double err = (one_sided(1e-6) - k * v).cwiseAbs().maxCoeff() / kmax;
    std::printf("  direction (%+.2f %+.2f %+.2f | %+.2f %+.2f %+.2f): max |K v - FD| / max |K| = %.3e (step 1e-6 delta), "
                "%.3e (1e-5 delta)\n", v[0], v[1], v[2], v[3], v[4], v[5], err, coarse);
    EXPECT_LT(err, 1e-7);
  }
  // No tangential stiffness along the slip direction: the force on 0 along s changes under a
  // motion along s by the pre-stress term F_n / r alone.
  Eigen::VectorXd v = Eigen::VectorXd::Zero(12);
  v.segment<3>(0) = -s;
  const Eigen::VectorXd kv = k * v;
  EXPECT_NEAR(kv.segment<3>(0).dot(s), st.contacts[0].normal_force / r0, 1e-9 * kmax);
}

TEST(FrictionalStiffness, FrictionlessLimitIsTheHessianAndTheModuli) {
  const State& st = Frictionless();
  const FrictionalOptions law = Law(0.0);
  const std::vector<FrictionalContact> fc = FrictionalContacts(law, st);
  FrictionalStiffnessOptions so;
  so.friction = 0.0;
  const FrictionalStiffnessSystem fs = AssembleFrictionalStiffness(fc, st.packing.size(), so);
  ASSERT_FALSE(fs.rotations);
  const std::vector<PairContact> pc = ForceContacts(st.packing, ContactLaw{});
  const StiffnessSystem hs = AssembleStiffness(pc, st.packing.size());
  ASSERT_EQ(fs.dofs(), hs.dofs());
  EXPECT_EQ(fs.pinned, hs.pinned);
  const Eigen::MatrixXd a = Eigen::MatrixXd(fs.stiffness);
  const Eigen::MatrixXd b = Eigen::MatrixXd(FullFromUpper(hs.hessian));
  const double diff = (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff();
  const double xdiff = (fs.xi - hs.xi).cwiseAbs().maxCoeff() / hs.xi.cwiseAbs().maxCoeff();
  ModuliOptions mo;
  const ModuliSummary m0 = ComputeModuli(mo, st.packing);
  const ModuliSummary m1 = ComputeFrictionalModuliFromContacts(mo, 0.0, fc, st.packing.size(),
                                                               st.packing.box.Volume(), st.packing.PackingFraction());
  const double scale = m0.c_affine.cwiseAbs().maxCoeff();
  const double caff = (m1.c_affine - m0.c_affine).cwiseAbs().maxCoeff() / scale;
  const double crel = (m1.c_relaxed - m0.c_relaxed).cwiseAbs().maxCoeff() / scale;
  std::printf("  K vs H %.3e, Xi %.3e, C_aff %.3e, C %.3e; K = %.6g / %.6g Pa, G = %.6g / %.6g Pa\n", diff, xdiff, caff,
              crel, m1.bulk, m0.bulk, m1.shear, m0.shear);
  EXPECT_LT(diff, 1e-12);
  EXPECT_LT(xdiff, 1e-12);
  EXPECT_LT(caff, 1e-12);
  EXPECT_LT(crel, 1e-10);
  EXPECT_EQ(m1.n_rattlers, m0.n_rattlers);
  EXPECT_EQ(m1.positive_definite, m0.positive_definite);
}

TEST(FrictionalStiffness, StabilitySpectrumIsTheSymmetricPartsLowestEigenvalues) {
  // mu = 0: the frictionless Hessian's lowest modes (modes.h), eigenvalue for eigenvalue.
  const State& st0 = Frictionless();
  LowestModesOptions o;
  o.k = 10;
  const LowestModesSummary h = LowestModes(o, st0.packing, ContactLaw{});
  const LowestModesSummary f0 = LowestFrictionalModes(o, 0.0, FrictionalContacts(Law(0.0), st0), st0.packing.size());
  ASSERT_EQ(h.termination, Termination::kConverged) << h.message;
  ASSERT_EQ(f0.termination, Termination::kConverged) << f0.message;
  ASSERT_EQ(f0.eigenvalues.size(), h.eigenvalues.size());
  double d0 = 0.0;
  for (std::size_t i = 0; i < h.eigenvalues.size(); ++i)
    d0 = std::max(d0, std::abs(f0.eigenvalues[i] - h.eigenvalues[i]) / h.mean_diagonal);
  EXPECT_LT(d0, 1e-10);
  EXPECT_EQ(f0.jammed, h.jammed);
  // mu = 0.3, springs loaded, some sliding: Lanczos on 6N' unknowns against the dense spectrum
  // of the same symmetric part (its three translation zeros removed), and the verdict against
  // moduli's positive_definite (CHOLMOD on the pinned matrix).
  const State& st = Frictional();
  const FrictionalOptions law = Law(0.3);
  const std::vector<FrictionalContact> contacts = FrictionalContacts(law, st);
  o.min_contacts = 2;
  const LowestModesSummary f = LowestFrictionalModes(o, 0.3, contacts, st.packing.size());
  ASSERT_EQ(f.termination, Termination::kConverged) << f.message;
  FrictionalStiffnessOptions so;
  so.friction = 0.3;
  so.pin_one_particle = false;
  const FrictionalStiffnessSystem sys = AssembleFrictionalStiffness(contacts, st.packing.size(), so);
  ASSERT_EQ(sys.dofs(), f.dofs);
  const Eigen::MatrixXd k = Eigen::MatrixXd(sys.stiffness);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (k + k.transpose()), Eigen::EigenvaluesOnly);
  std::vector<double> dense(es.eigenvalues().data(), es.eigenvalues().data() + es.eigenvalues().size());
  for (int t = 0; t < 3; ++t)  // the translations: the eigenvalues nearest zero
    dense.erase(std::min_element(dense.begin(), dense.end(),
                                 [](double a, double b) { return std::abs(a) < std::abs(b); }));
  double d = 0.0;
  for (std::size_t i = 0; i < f.eigenvalues.size(); ++i)
    d = std::max(d, std::abs(f.eigenvalues[i] - dense[i]) / f.mean_diagonal);
  std::printf("  mu = 0.3: %zu dofs, lambda_1 = %.4g of the mean diagonal, %zu negative; Lanczos vs dense %.2e\n",
              f.dofs, f.eigenvalues.front() / f.mean_diagonal, f.negative_modes, d);
  EXPECT_LT(d, 1e-9);
  ModuliOptions mo;
  mo.min_contacts = 2;
  const ModuliSummary m = ComputeFrictionalModuli(mo, law, st);
  EXPECT_EQ(f.jammed, m.positive_definite) << f.message;
  // All sticking (mu = 1 on the frictionless packing, springs at zero): stable, and the lowest
  // eigenvalue is positive.
  const LowestModesSummary f1 = LowestFrictionalModes(o, 1.0, FrictionalContacts(Law(1.0), st0), st0.packing.size());
  const ModuliSummary m1 = ComputeFrictionalModuli(mo, Law(1.0), st0);
  EXPECT_TRUE(f1.jammed) << f1.message;
  EXPECT_TRUE(m1.positive_definite) << m1.message;
  EXPECT_GT(f1.eigenvalues.front(), 0.0);
  // The moduli's factor of that matrix (one grain pinned) reused for the spectrum: sigma = 0,
  // no factorisation, the same eigenvalues to 1e-10 of the mean diagonal.
  const std::vector<FrictionalContact> c1 = FrictionalContacts(Law(1.0), st0);
  std::unique_ptr<PinnedFactor> factor;
  const ModuliSummary m1k = ComputeFrictionalModuliFromContacts(mo, 1.0, c1, st0.packing.size(),
                                                                st0.packing.box.Volume(), 0.0, &factor);
  ASSERT_TRUE(factor);
  EXPECT_EQ(m1k.c_relaxed, m1.c_relaxed);  // keeping the factor changes nothing in the moduli
  const LowestModesSummary f1r = LowestFrictionalModes(o, 1.0, c1, st0.packing.size(), factor.get());
  ASSERT_EQ(f1r.termination, Termination::kConverged) << f1r.message;
  EXPECT_TRUE(f1r.factor_reused);
  EXPECT_EQ(f1r.sigma, 0.0);
  ASSERT_EQ(f1r.eigenvalues.size(), f1.eigenvalues.size());
  double dr = 0.0;
  for (std::size_t i = 0; i < f1.eigenvalues.size(); ++i)
    dr = std::max(dr, std::abs(f1r.eigenvalues[i] - f1.eigenvalues[i]) / f1.mean_diagonal);
  std::printf("  mu = 1, the moduli's factor reused: %ld solves (%ld with a factorisation), difference %.2e\n",
              f1r.operations, f1.operations, dr);
  EXPECT_LT(dr, 1e-10);
  EXPECT_EQ(f1r.jammed, f1.jammed);
  // A factor of another matrix (mu = 0.3's springs) is not taken: the spectrum is the one
  // factorised anew, bit for bit.
  const LowestModesSummary f1x = LowestFrictionalModes(o, 0.3, contacts, st.packing.size(), factor.get());
  EXPECT_FALSE(f1x.factor_reused);
  EXPECT_EQ(f1x.eigenvalues, f.eigenvalues);
}

TEST(FrictionalStiffness, FreeSpinsAreTurnsAboutTheLineThroughTheContactPoints) {
  // A grain with two contacts in balance is a two-force member: its contact forces lie on the
  // line through its two contact points (lever arm R along the normals), and turning about that
  // line deforms neither contact: a zero mode that is not an instability. Grain 0 below, touched
  // by grains 1 and 2 with normals 160 degrees apart and sticking forces along that line: the
  // assembler finds exactly this turn as grain 0's one free spin; it costs no work (v^T K v = 0)
  // and, to first order in the pre-stress F_n / (k_n r), carries no force, stress or strain force
  // (K v, S v, Xi^T v), so pinning it leaves the moduli unchanged to that order.
  const double r0 = kR, r1 = 1.2 * kR, r2 = kR, overlap = 1e-3 * kR;
  const Vec3 n1 = Vec3(1.0, 0.2, 0.1).normalized();  // from grain 1 to grain 0
  const Vec3 n2 = (-std::cos(160.0 * M_PI / 180.0) * -n1 +
                   std::sin(160.0 * M_PI / 180.0) * n1.cross(Vec3::UnitZ()).normalized()) .normalized();
  const Vec3 p1 = -r0 * n1, p2 = -r0 * n2;  // contact points relative to grain 0's centre
  const Vec3 u = (p2 - p1).normalized();
  const double alpha = 0.01;  // [N]
  std::vector<FrictionalContact> contacts(2);
  const Vec3 n[2] = {n1, n2};
  const double rj[2] = {r1, r2};
  const Vec3 f[2] = {alpha * u, -alpha * u};  // on grain 0, along the line p1 p2, compressive
  for (int c = 0; c < 2; ++c) {
    FrictionalContact& fc = contacts[c];
    fc.i = 0;
    fc.j = std::size_t(c + 1);
    fc.branch = (r0 + rj[c] - overlap) * n[c];
    fc.normal_force = f[c].dot(n[c]);
    fc.tangential = f[c] - fc.normal_force * n[c];
    fc.normal_stiffness = 2e6;
    fc.tangential_stiffness = 1.5e6;
    ASSERT_GT(fc.normal_force, 0.0);
    ASSERT_LT(fc.tangential.norm(), 0.3 * fc.normal_force);  // sticking at mu = 0.3
  }
  FrictionalStiffnessOptions so;
  so.friction = 0.3;
  so.min_contacts = 0;
  so.pin_one_particle = false;
  const FrictionalStiffnessSystem sys = AssembleFrictionalStiffness(contacts, 3, so);
  std::vector<const FrictionalStiffnessSystem::FreeSpin*> spins;
  for (const auto& fs : sys.free_spins)
    if (fs.grain == 0) spins.push_back(&fs);
  ASSERT_EQ(spins.size(), 1u);
  const Eigen::Matrix<double, 6, 1>& v6 = spins[0]->motion;
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = p1.cross(u);  // the centre moves with u x (0 - p1)
  e.tail<3>() = r0 * u;       // R theta
  e.normalize();
  Eigen::VectorXd v = Eigen::VectorXd::Zero(sys.dofs());
  v.segment<3>(sys.translation_dof[0]) = v6.head<3>();
  v.segment<3>(sys.rotation_dof[0]) = v6.tail<3>();
  const double kmax = Eigen::MatrixXd(sys.stiffness).cwiseAbs().maxCoeff();
  const double dir = 1.0 - std::abs(e.dot(v6));
  const double kv = (sys.stiffness * v).cwiseAbs().maxCoeff() / kmax;
  const double sv = (sys.stress_response * v).norm() / sys.stress_response.norm();
  const double xv = (sys.xi.transpose() * v).norm() / sys.xi.norm();
  // The turn moves the centre, so the normals turn and the forces with them: what the neighbours
  // feel is the pre-stress term, of relative size F_n / (k_n r) (the geometric scale, ~ delta / r).
  const double geometric = contacts[0].normal_force / (contacts[0].normal_stiffness * contacts[0].branch.norm());
  std::printf("  1 - |cos| to the turn %.2e; |K v| %.2e of max|K|; |S v| %.2e, |Xi^T v| %.2e; F_n/(k_n r) %.2e\n", dir,
              kv, sv, xv, geometric);
  EXPECT_LT(dir, 1e-10);
  EXPECT_LT(kv, geometric);
  EXPECT_LT(sv, geometric);
  EXPECT_LT(xv, geometric);
  // The second-order work of the turn vanishes (a two-force member's forces lie on the axis):
  // below the square of the pre-stress scale.
  const double work = v.dot(sys.stiffness * v) / kmax;
  std::printf("  v^T K v %.2e of max|K|\n", work);
  EXPECT_LT(std::abs(work), geometric * geometric);
}

// sigma_t (tension positive, symmetric) of a frictional state.
Mat3 Tension(const FrictionalOptions& law, const State& st) {
  const FrictionalReport r = FrictionalForces(law, st);
  return -0.5 * (r.stress + r.stress.transpose());
}

TEST(FrictionalStiffness, PreconditionedGmresMatchesTheDirectSolvers) {
  // Loaded springs and sliding contacts: K is not symmetric, so the default solver iterates
  // (GMRES preconditioned by the CHOLMOD factor of the symmetric part). Its moduli equal those of
  // UMFPACK's sparse LU and of the dense LU (full pivoting) of the same matrix.
  const State& st = Frictional();
  const FrictionalOptions law = Law(0.3);
  const std::vector<FrictionalContact> contacts = FrictionalContacts(law, st);
  const FrictionalStiffnessSystem sys = AssembleFrictionalStiffness(contacts, st.packing.size(), [] {
    FrictionalStiffnessOptions o;
    o.friction = 0.3;
    return o;
  }());
  const Eigen::SparseMatrix<double> kt = sys.stiffness.transpose();
  const double asym = (sys.stiffness - kt).norm() / (sys.stiffness + kt).norm();
  std::printf("  |K - K^T| / |K + K^T| = %.3e, %zu sliding\n", asym, sys.sliding);
  EXPECT_GT(asym, 1e-6);
  ModuliSummary m[3];
  const ModuliOptions::Solver solvers[3] = {ModuliOptions::Solver::kCholmod, ModuliOptions::Solver::kUmfpack,
                                            ModuliOptions::Solver::kDense};
  for (int k = 0; k < 3; ++k) {
    ModuliOptions mo;
    mo.min_contacts = 2;
    mo.solver = solvers[k];
    m[k] = ComputeFrictionalModuli(mo, law, st);
    std::printf("  %-44s K = %.12g Pa, G = %.12g Pa, residual %.2e\n", m[k].solver.c_str(), m[k].bulk, m[k].shear,
                m[k].solve_residual);
    ASSERT_TRUE(m[k].positive_definite) << m[k].message;
    EXPECT_LT(m[k].solve_residual, 1e-12);
  }
  EXPECT_NE(m[0].solver.find("GMRES"), std::string::npos) << m[0].message;
  EXPECT_GT(m[0].solve_iterations, 0);
  EXPECT_EQ(m[1].solver, "umfpack LU");
  for (int k = 1; k < 3; ++k)
    EXPECT_LT((m[k].c_relaxed - m[0].c_relaxed).norm(), 1e-9 * m[0].c_relaxed.norm()) << m[k].solver;
  // The frictionless solver by name is refused: the matrix is not symmetric.
  ModuliOptions eo;
  eo.min_contacts = 2;
  eo.solver = ModuliOptions::Solver::kEigenLdlt;
  EXPECT_THROW(ComputeFrictionalModuli(eo, law, st), Error);
}

TEST(FrictionalStiffness, BruteForceStrainsGiveTheMatrixModuli) {
  // The frictionless packing with mu = 1: every spring starts at zero and none slides at 1e-7.
  const State& st0 = Frictionless();
  const FrictionalOptions law = Law(1.0);
  ModuliOptions mo;
  mo.min_contacts = 2;
  const ModuliSummary m = ComputeFrictionalModuli(mo, law, st0);
  ASSERT_TRUE(m.positive_definite) << m.message;
  ASSERT_FALSE(m.regularized);
  const Mat3 s0 = Tension(law, st0);
  const double eps = 1e-7;
  double worst = 0.0;
  for (int a = 0; a < 6; ++a) {
    int i, j;
    VoigtPair(a, &i, &j);
    Mat3 g = Mat3::Zero();  // displacement gradient: e_ii, or the simple shear 2 e_ij = g_ij (i < j)
    g(i, j) = 1.0;
    Mat3 ds[2];
    for (int sgn = 0; sgn < 2; ++sgn) {
      State st = st0;
      const double e = sgn ? -eps : eps;
      const FrictionalSummary r = FrictionalIncrement(law, Mat3::Identity() + e * g, st);
      ASSERT_EQ(r.termination, Termination::kConverged) << r.message;
      EXPECT_EQ(r.report.sliding, 0u);
      ds[sgn] = Tension(law, st);
    }
    const Mat3 measured = (ds[0] - ds[1]) / (2.0 * eps);
    const Mat3 w = 0.5 * (g - g.transpose());
    Vector6 e = Vector6::Zero();
    e[a] = 1.0;
    const Mat3 predicted = [&] {
      const Vector6 v = m.c_relaxed * e;
      Mat3 t;
      t << v[0], v[5], v[4], v[5], v[1], v[3], v[4], v[3], v[2];
      return Mat3(t + w * s0 - s0 * w);
    }();
    const double err = (measured - predicted).norm() / predicted.norm();
    std::printf("  strain %d: |d sigma| %.6g Pa per unit strain, relative difference %.3e\n", a, predicted.norm(), err);
    worst = std::max(worst, err);
  }
  EXPECT_LT(worst, 1e-4);
  // Sticking springs stiffen shear more than compression.
  ModuliOptions m0o;
  const ModuliSummary m0 = ComputeModuli(m0o, st0.packing);
  std::printf("  mu = 1: K = %.6g Pa, G = %.6g Pa, G/K = %.4f; frictionless: K = %.6g Pa, G = %.6g Pa, G/K = %.4f\n",
              m.bulk, m.shear, m.g_over_k, m0.bulk, m0.shear, m0.g_over_k);
  EXPECT_GT(m.g_over_k, m0.g_over_k);
  EXPECT_GT(m.shear, m0.shear);
}

TEST(FrictionalStiffness, DemPureShearGivesTheMatrixShearStress) {
  const State& st0 = Frictionless();
  const FrictionalOptions law = Law(1.0);
  ModuliOptions mo;
  mo.min_contacts = 2;
  const ModuliSummary m = ComputeFrictionalModuli(mo, law, st0);
  const double eps = 1e-5;
  Vector6 e = Vector6::Zero();
  e << eps, -eps, 0.0, 0.0, 0.0, 0.0;
  const Vector6 predicted = m.c_relaxed * e;  // tension positive
  // The DEM: the same law (mu = 1, lever R as the quasi-static stage), restitution 0.5 and a
  // global damping of 1/(200 dt); first 20 000 steps at rest (the baseline), then the strain
  // in 20 000 steps, then 20 000 steps of relaxation at fixed cell.
  const Material mat = law.material;
  const double dt = 0.1 * RayleighTime(mat, kR);
  const int steps = 20000;
  DemOptions o;
  o.restitution = 0.5;
  o.time_step = dt;
  o.global_damping = 1.0 / (200.0 * dt);
  o.lever_arm = DemOptions::LeverArm::kRadius;
  o.steps = steps;
  // (xx - yy) / 2 of the tension-positive stress change, baseline to relaxed.
  auto shear_by_dem = [&](bool affine_tangential, DemSummary* relaxed) {
    DemOptions d = o;
    d.affine_tangential = affine_tangential;
    State st = st0;
    const DemSummary base = RunDem(d, mat, st);
    EXPECT_EQ(base.termination, Termination::kConverged) << base.message;
    d.strain_rate = Vec3(eps, -eps, 0.0) / (steps * dt);
    const DemSummary strained = RunDem(d, mat, st);
    EXPECT_EQ(strained.termination, Termination::kConverged) << strained.message;
    d.strain_rate = Vec3::Zero();
    *relaxed = RunDem(d, mat, st);
    EXPECT_EQ(relaxed->termination, Termination::kConverged) << relaxed->message;
    const Mat3 ds = -(relaxed->stress - base.stress);
    return 0.5 * (ds(0, 0) - ds(1, 1));
  };
  DemSummary relaxed;
  const double shear_dem = shear_by_dem(true, &relaxed), shear_matrix = 0.5 * (predicted[0] - predicted[1]);
  EXPECT_EQ(relaxed.sliding_contacts, 0u);
  std::printf("  pure shear %.0e: (d sigma_xx - d sigma_yy) / 2 = %.6g Pa (DEM), %.6g Pa (matrix), ratio %.5f; "
              "kinetic / elastic %.2e\n", eps, shear_dem, shear_matrix, shear_dem / shear_matrix,
              relaxed.kinetic / (relaxed.elastic_normal + relaxed.elastic_tangential));
  EXPECT_NEAR(shear_dem / shear_matrix, 1.0, 0.03);
  // Without the affine loading of the springs (LAMMPS's remap x) the DEM is softer in shear.
  DemSummary remap_x;
  const double shear_remap = shear_by_dem(false, &remap_x);
  std::printf("  without the affine spring loading: %.6g Pa (ratio %.4f)\n", shear_remap, shear_remap / shear_matrix);
  EXPECT_LT(shear_remap, 0.97 * shear_matrix);
}

}  // namespace
}  // namespace jampack
