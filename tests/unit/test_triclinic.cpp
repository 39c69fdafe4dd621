// Triclinic cells (issue 13, items 3 and 4): the lean force loop in a tilted cell against a
// brute-force sum over periodic images and the reference loop of energy.h; simple shear applied
// by tilting the cell and re-minimised, against the stiffness matrix's relaxed moduli; and the
// enthalpy minimisation over all six cell strains (shear-stabilised packings), whose end state
// must have the stress tensor p I, force balance, and a positive definite relaxed C.
#include "jampack/core/error.h"
#include "jampack/core/rng.h"
#include "jampack/soft/energy.h"
#include "jampack/soft/force_field.h"
#include "jampack/soft/minimizer.h"
#include "jampack/stiffness/hessian.h"
#include "jampack/stiffness/jamming_verdict.h"
#include "jampack/stiffness/moduli.h"

#include "support/lattice.h"
#include "support/soft_jammed.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>

namespace jampack {
namespace {

const double kR0 = 1e-4;

// A compressed, noisy, polydisperse FCC crystal (as test_force_field.cpp) mapped into the
// triclinic cell h' = T h by its fractional coordinates, so that the tilts change the
// overlaps: some grains unwrapped by a whole (tilted) cell vector.
Packing TiltedDisordered(std::uint64_t seed, int cells, double xy, double xz, double yz) {
  Packing p = testing_support::Fcc(cells, 2.0 * std::sqrt(2.0) * kR0 * (1.0 - 2e-3), kR0, 0.0);
  Rng rng(seed);
  const Vec3 L = p.box.Lengths();
  const Box tilted = Box::Triclinic(L[0], L[1], L[2], xy * L[1], xz * L[2], yz * L[2]);
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.radius[i] *= 1.0 + 5e-4 * rng.Uniform(-1, 1);
    Vec3 s = p.box.ToFractional(p.position[i]) + 2e-4 * Vec3(rng.Normal(), rng.Normal(), rng.Normal());
    if (i % 7 == 0) s[i % 3] += 1.0;
    p.position[i] = tilted.FromFractional(s);
  }
  p.box = tilted;
  return p;
}

// Hertz energy and virial by brute force: every pair, every image n in [-2, 2]^3 of j.
void BruteForce(const Packing& p, double* energy, Mat3* virial, std::size_t* contacts) {
  const ContactLaw law;
  const double es = EffectiveYoungModulus(law.material);
  *energy = 0.0;
  *virial = Mat3::Zero();
  *contacts = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j)
      for (int a = -2; a <= 2; ++a)
        for (int b = -2; b <= 2; ++b)
          for (int c = -2; c <= 2; ++c) {
            const Vec3 d = p.position[j] - p.position[i] + p.box.h() * Vec3(a, b, c);
            const double r = d.norm(), sum = p.radius[i] + p.radius[j];
            // Only images near the minimum image: positions are at most one cell outside.
            if (r >= sum) continue;
            const double delta = sum - r, rs = p.radius[i] * p.radius[j] / sum;
            const double F = 4.0 / 3.0 * es * std::sqrt(rs) * std::pow(delta, 1.5);
            *energy += 8.0 / 15.0 * es * std::sqrt(rs) * std::pow(delta, 2.5);
            *virial += (F / r) * d * d.transpose();
            ++*contacts;
          }
}

TEST(TriclinicForceField, EqualsBruteForceOverImagesAndTheReferenceLoop) {
  const ContactLaw law;
  // (tilts as fractions of the edge lengths; the last case a large list: the branch-free loop)
  struct Case {
    std::uint64_t seed;
    int cells;
    double xy, xz, yz;
  };
  for (const Case& k : {Case{1, 4, 0.02, 0.0, 0.0}, Case{2, 4, 0.0, -0.03, 0.01}, Case{3, 4, 0.3, -0.2, 0.25},
                        Case{4, 11, 0.01, 0.02, -0.015}}) {
    const Packing p = TiltedDisordered(k.seed, k.cells, k.xy, k.xz, k.yz);
    ASSERT_FALSE(p.box.IsOrthorhombic());
    SoftForceField ff(p, law, 0.3 * kR0);
    std::vector<double> q(3 * p.size()), f(3 * p.size());
    ff.Gather(p.position, q.data());
    ForceFieldResult r;
    ff.Evaluate(q.data(), f.data(), &r);
    std::vector<Vec3> force;
    ff.Scatter(f.data(), &force);

    VerletList list(0.3 * kR0);
    list.Build(p);
    const EnergyResult ref = ComputeEnergy(p, law, list, true);
    ASSERT_GT(ref.n_contacts, 100u);
    EXPECT_EQ(r.contacts, ref.n_contacts);
    EXPECT_NEAR(r.energy, ref.energy, 1e-12 * ref.energy);
    // The two loops compute the branch vectors with the tilts in another order: the overlaps
    // agree to ~eps |x| / delta ~ 1e-12 relative here (|x| up to two cells, delta ~ 1e-3 R).
    double fscale = 0.0;
    for (const Vec3& v : ref.force) fscale = std::max(fscale, v.norm());
    for (std::size_t i = 0; i < p.size(); ++i)
      ASSERT_LE((force[i] - ref.force[i]).norm(), 1e-11 * fscale) << "grain " << i << " seed " << k.seed;
    EXPECT_LE((r.Virial() / p.box.Volume() - ref.stress).norm(), 1e-12 * ref.stress.norm());

    if (k.cells <= 4) {  // O(N^2 * 125): the small cases
      double e = 0.0;
      Mat3 w;
      std::size_t nc = 0;
      BruteForce(p, &e, &w, &nc);
      EXPECT_EQ(r.contacts, nc) << "seed " << k.seed;
      EXPECT_NEAR(r.energy, e, 1e-12 * e);
      EXPECT_LE((r.Virial() - w).norm(), 1e-12 * w.norm());
    }
    std::printf("  seed %llu tilts (%.3g, %.3g, %.3g): %zu grains, %zu contacts, U %.6e J\n",
                static_cast<unsigned long long>(k.seed), k.xy, k.xz, k.yz, p.size(), r.contacts, r.energy);
  }
}

// Threads in a tilted cell: every output bit for bit the serial loop's (the chunks re-evaluate
// the incoming pairs with the same tilted staging).
TEST(TriclinicForceField, ThreadsGiveTheSameBits) {
  const Packing p = TiltedDisordered(4, 11, 0.01, 0.02, -0.015);
  const ContactLaw law;
  std::vector<double> f1, e1;
  for (int threads : {1, 2, 3}) {
    SoftForceField ff(p, law, 0.3 * kR0, threads);
    std::vector<double> q(3 * p.size()), f(3 * p.size());
    ff.Gather(p.position, q.data());
    ForceFieldResult r;
    ff.Evaluate(q.data(), f.data(), &r);
    std::vector<double> e = {r.energy, r.virial[0], r.virial[1], r.virial[2], r.virial[3], r.virial[4], r.virial[5],
                             r.sum_normal_force, r.max_stiffness, r.sum_overlap};
    if (threads == 1) {
      f1 = f;
      e1 = e;
      continue;
    }
    EXPECT_EQ(std::memcmp(f.data(), f1.data(), f.size() * sizeof(double)), 0) << threads << " threads";
    EXPECT_EQ(std::memcmp(e.data(), e1.data(), e.size() * sizeof(double)), 0) << threads << " threads";
  }
}

TEST(TriclinicForceField, RejectsLowerTriangularAndTooTiltedCells) {
  Packing p = TiltedDisordered(1, 4, 0.0, 0.0, 0.0);
  const ContactLaw law;
  Mat3 h = p.box.h();
  h(1, 0) = 0.1 * h(0, 0);
  p.box = Box::FromMatrix(h);
  EXPECT_THROW(SoftForceField(p, law, 0.3 * kR0), Error);
  // A tilt of 5 edge lengths leaves a perpendicular width below twice the search radius.
  p = TiltedDisordered(1, 4, 0.0, 0.0, 0.0);
  const Vec3 L = p.box.Lengths();
  p.box = Box::Triclinic(L[0], L[1], L[2], 5.0 * L[0], 0.0, 0.0);
  EXPECT_THROW(SoftForceField(p, law, 0.3 * kR0), Error);
}

// The symmetric strain F = I + E applied as its upper-triangular factor (F = Q U, QR): the cell
// and the grains deformed by U, re-minimised at fixed cell, and the stress rotated back by Q.
TEST(TriclinicModuli, SimpleShearsReMinimisedMatchTheStiffnessMatrix) {
  const State st = testing_support::SoftJammed(100, 11, 1e6, kR0);
  const Packing& p0 = st.packing;
  const ContactLaw law;
  ModuliOptions mo;
  const ModuliSummary s = ComputeModuli(mo, p0);
  std::printf("  %s\n", s.BriefReport().c_str());
  VerletList l0(0.2 * kR0);
  l0.Build(p0);
  const Mat3 sigma0 = ComputeEnergy(p0, law, l0, false).stress;
  const double amp = 1e-7;
  for (int a = 0; a < 6; ++a) {
    Vector6 e = Vector6::Zero();
    e[a] = amp;
    const Mat3 F = Mat3::Identity() + StrainTensor(e);
    // F = Q U with U upper triangular, positive diagonal.
    Eigen::HouseholderQR<Mat3> qr(F);
    Mat3 Q = qr.householderQ(), U = qr.matrixQR().triangularView<Eigen::Upper>();
    for (int k = 0; k < 3; ++k)
      if (U(k, k) < 0) U.row(k) *= -1.0, Q.col(k) *= -1.0;
    ASSERT_LT((Q * U - F).norm(), 1e-15);
    Packing p = p0;
    Mat3 h = U * p0.box.h();
    h(1, 0) = h(2, 0) = h(2, 1) = 0.0;  // (exact zeros: upper triangular by construction)
    p.box = Box::FromMatrix(h);
    for (Vec3& x : p.position) x = U * x;
    MinimizerOptions o = ProtocolMinimizerDefaults();
    o.force_tolerance = 1e-13;
    const MinimizerSummary m = Minimize(o, law, p);
    ASSERT_EQ(m.termination, Termination::kConverged) << m.message;
    VerletList l(0.2 * kR0);
    l.Build(p);
    const Mat3 sigma = Q * ComputeEnergy(p, law, l, false).stress * Q.transpose();
    const auto col = (-(StressVoigt(sigma) - StressVoigt(sigma0)) / amp).eval();  // tension positive
    const double rel = (col - s.c_relaxed.col(a)).cwiseAbs().maxCoeff() / s.c_relaxed.cwiseAbs().maxCoeff();
    std::printf("  strain %d (%s): C_aa brute force %.8g Pa, matrix %.8g Pa (%+.2e); column deviation %.2e of max "
                "|C|; %lld evaluations\n",
                a, a < 3 ? "normal" : "shear, tilted cell", col[a], s.c_relaxed(a, a), col[a] / s.c_relaxed(a, a) - 1.0,
                rel, static_cast<long long>(m.evaluations));
    EXPECT_NEAR(col[a] / s.c_relaxed(a, a), 1.0, 1e-4) << "strain " << a;
    EXPECT_LT(rel, 1e-4) << "strain " << a;
  }
}

// Enthalpy over positions and all six cell strains: a small packing that is unstable to some
// shear at fixed cubic cell ends, shear-stabilised, at stress p I with a positive definite C.
TEST(CellRelax, AllStrainsGiveShearStablePackingsAtTheTargetStress) {
  const ContactLaw law;
  int stabilised = 0;
  for (std::uint64_t seed : {3u, 5u, 8u}) {
    for (double pressure : {1e4, 1e6}) {
      const State st = testing_support::SoftJammed(100, seed, pressure, kR0);
      JammingVerdictOptions vo;
      const JammingVerdict before = AssessJamming(st.packing, law, vo);
      Packing p = st.packing;
      MinimizerOptions o = ProtocolMinimizerDefaults();
      o.target_pressure = pressure;
      o.relax_cell = MinimizerOptions::CellRelax::kAll;
      o.pressure_tolerance = 1e-9;
      const MinimizerSummary m = Minimize(o, law, p);
      ASSERT_EQ(m.termination, Termination::kConverged) << m.message;
      ASSERT_TRUE(p.box.IsUpperTriangular());
      VerletList l(0.2 * kR0);
      l.Build(p);
      const EnergyResult r = ComputeEnergy(p, law, l, true);
      const Mat3 dev = r.stress - pressure * Mat3::Identity();
      double fmax = 0.0, fsum = 0.0;
      for (const Vec3& f : r.force) fmax = std::max(fmax, f.norm());
      for (const PairContact& c : r.contacts) fsum += c.normal_force;
      const double residual = fmax / (fsum / r.contacts.size());
      EXPECT_LT(dev.cwiseAbs().maxCoeff(), 1e-9 * pressure) << "seed " << seed;
      EXPECT_LT(residual, 1e-9);
      ModuliOptions mo;
      const ModuliSummary ms = ComputeModuli(mo, p);
      EXPECT_TRUE(ms.positive_definite) << "seed " << seed;
      EXPECT_TRUE(ms.rigid) << "seed " << seed << ": relaxed C eigenvalue " << ms.min_eigenvalue;
      const JammingVerdict after = AssessJamming(p, law, vo);
      EXPECT_NE(after.line.find("JAMMED, shear-stable"), std::string::npos) << after.line;
      if (!before.shear_stable) ++stabilised;
      std::printf("  seed %llu p %.0e: before: %s\n    after: tilts (%.2e, %.2e, %.2e) of L, |dev stress| %.2e p, "
                  "residual %.2e, C_min %.4g Pa, %lld evaluations\n    %s\n",
                  static_cast<unsigned long long>(seed), pressure, before.line.c_str(), p.box.h()(0, 1) / p.box.h()(0, 0),
                  p.box.h()(0, 2) / p.box.h()(0, 0), p.box.h()(1, 2) / p.box.h()(0, 0),
                  dev.cwiseAbs().maxCoeff() / pressure, residual, ms.min_eigenvalue,
                  static_cast<long long>(m.evaluations), after.line.c_str());
    }
  }
  // The cases include packings that were unstable to shear in the cubic cell.
  EXPECT_GT(stabilised, 0);
}

// The energy at fixed volume over the positions and the five shape strains: the volume stays,
// the stress becomes isotropic, and the packing shear-stable.
TEST(CellRelax, ShapeAtFixedVolumeGivesAnIsotropicStressAndAShearStablePacking) {
  const ContactLaw law;
  int stabilised = 0;
  for (std::uint64_t seed : {3u, 8u, 13u}) {
    const State st = testing_support::SoftJammed(100, seed, 1e7, kR0);
    const JammingVerdict before = AssessJamming(st.packing, law);
    Packing p = st.packing;
    MinimizerOptions o = ProtocolMinimizerDefaults();
    o.relax_cell = MinimizerOptions::CellRelax::kShape;
    o.pressure_tolerance = 1e-9;
    const MinimizerSummary m = Minimize(o, law, p);
    ASSERT_EQ(m.termination, Termination::kConverged) << m.message;
    EXPECT_NEAR(p.box.Volume() / st.packing.box.Volume(), 1.0, 1e-14);
    VerletList l(0.2 * kR0);
    l.Build(p);
    const EnergyResult r = ComputeEnergy(p, law, l, false);
    const double pm = r.stress.trace() / 3.0;
    const Mat3 dev = r.stress - pm * Mat3::Identity();
    EXPECT_LT(dev.cwiseAbs().maxCoeff(), 1e-9 * pm) << "seed " << seed;
    const JammingVerdict after = AssessJamming(p, law);
    EXPECT_NE(after.line.find("JAMMED, shear-stable"), std::string::npos) << after.line;
    if (!before.shear_stable) ++stabilised;
    std::printf("  seed %llu: before: %s\n    after (p %.6g Pa, |dev| %.2e p, %lld evaluations): %s\n",
                static_cast<unsigned long long>(seed), before.line.c_str(), pm, dev.cwiseAbs().maxCoeff() / pm,
                static_cast<long long>(m.evaluations), after.line.c_str());
  }
  EXPECT_GT(stabilised, 0);
  MinimizerOptions bad = ProtocolMinimizerDefaults();
  bad.relax_cell = MinimizerOptions::CellRelax::kShape;
  bad.target_pressure = 1e5;
  EXPECT_FALSE(bad.IsValid(nullptr));
  bad.relax_cell = MinimizerOptions::CellRelax::kAll;
  bad.target_pressure = 0.0;
  EXPECT_FALSE(bad.IsValid(nullptr));
}

}  // namespace
}  // namespace jampack
