// The lean force loop (soft/force_field.h) against the reference loop of energy.h (forces and
// virial to 1e-13 relative), the energy gradient by finite differences, Newton's third law, the
// FCC crystal's analytic pressure, the shared Hertz kernel bit for bit against the DEM's
// pair loop and HertzEvaluator, and every output bit for bit the same for 1-4 threads and for the
// AVX2 and SSE2 forms of the Hertz terms.
#include "jampack/contact/kernels.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"
#include "jampack/dem/dem.h"
#include "jampack/soft/energy.h"
#include "jampack/soft/force_field.h"

#include "support/lattice.h"
#include "../../src/soft/vector_ops.h"  // internal: vec::SetWide (the AVX2 or SSE2 form)

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace jampack {
namespace {

const double kR0 = 1e-4;

// Polydisperse (+-5 %) compressed FCC with noise: overlaps of ~1e-3 R0, some pairs open, some
// grains unwrapped by whole box lengths.
Packing Disordered(std::uint64_t seed, int cells = 4) {
  Packing p = testing_support::Fcc(cells, 2.0 * std::sqrt(2.0) * kR0 * (1.0 - 1e-3), kR0, 0.0);
  Rng rng(seed);
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.radius[i] *= 1.0 + 5e-4 * rng.Uniform(-1, 1);
    p.position[i] += 5e-4 * kR0 * Vec3(rng.Normal(), rng.Normal(), rng.Normal());
    if (i % 7 == 0) p.position[i] += p.box.h().col(i % 3);
  }
  return p;
}

ContactLaw Law(int kind) {
  ContactLaw law;
  if (kind == 1) {
    law.kind = ContactLaw::kHarmonic;
    law.epsilon = 1e-6;
    law.alpha = 2.0;
  } else if (kind == 2) {
    law.kind = ContactLaw::kHarmonic;
    law.epsilon = 1e-6;
    law.alpha = 2.5;
  }
  return law;
}

struct FieldEval {
  ForceFieldResult r;
  std::vector<Vec3> force;  // caller's order
};

FieldEval EvaluateField(const Packing& p, const ContactLaw& law) {
  SoftForceField ff(p, law, 0.3 * kR0);
  std::vector<double> q(3 * p.size()), f(3 * p.size());
  ff.Gather(p.position, q.data());
  FieldEval out;
  ff.Evaluate(q.data(), f.data(), &out.r);
  out.force.resize(p.size());
  ff.Scatter(f.data(), &out.force);
  return out;
}

EnergyResult Reference(const Packing& p, const ContactLaw& law) {
  VerletList v(0.3 * kR0);
  v.Build(p);
  return ComputeEnergy(p, law, v, true);
}

class FieldLaws : public ::testing::TestWithParam<int> {};

TEST_P(FieldLaws, ForcesAndVirialEqualTheReferenceLoop) {
  const ContactLaw law = Law(GetParam());
  // Seeds 1-3: 256 grains (the staging loop with a branch on the contact test); seed 4: 5324
  // grains, ~3e4 listed pairs (the branch-free loop of long lists).
  for (std::uint64_t seed : {1u, 2u, 3u, 4u}) {
    const Packing p = Disordered(seed, seed == 4 ? 11 : 4);
    const EnergyResult ref = Reference(p, law);
    const FieldEval fe = EvaluateField(p, law);
    ASSERT_GT(ref.n_contacts, 0u);
    EXPECT_EQ(fe.r.contacts, ref.n_contacts);
    EXPECT_NEAR(fe.r.energy, ref.energy, 1e-13 * ref.energy);
    double fscale = 0.0;
    for (const Vec3& f : ref.force) fscale = std::max(fscale, f.norm());
    double fsum = 0.0;
    for (const PairContact& c : ref.contacts) fsum += c.normal_force;
    fscale = std::max(fscale, fsum / ref.contacts.size());
    for (std::size_t i = 0; i < p.size(); ++i)
      ASSERT_LE((fe.force[i] - ref.force[i]).norm(), 1e-13 * fscale) << "grain " << i;
    const Mat3 w = fe.r.Virial() / p.box.Volume();
    EXPECT_LE((w - ref.stress).norm(), 1e-13 * ref.stress.norm());
    EXPECT_NEAR(fe.r.sum_normal_force, fsum, 1e-13 * fsum);
  }
}

TEST_P(FieldLaws, ForcesAreMinusTheEnergyGradient) {
  const ContactLaw law = Law(GetParam());
  Packing p = Disordered(7, 3);
  SoftForceField ff(p, law, 0.3 * kR0);
  const std::size_t n = p.size();
  std::vector<double> q(3 * n), f(3 * n), g(3 * n);
  ff.Gather(p.position, q.data());
  ForceFieldResult r;
  ff.Evaluate(q.data(), f.data(), &r);
  const double h = 1e-9 * kR0;
  double fmax = 0.0;
  for (double v : f) fmax = std::max(fmax, std::fabs(v));
  for (std::size_t k = 0; k < 3 * n; k += 7) {
    std::vector<double> qp = q, qm = q;
    qp[k] += h;
    qm[k] -= h;
    ForceFieldResult rp, rm;
    ff.Evaluate(qp.data(), g.data(), &rp);
    ff.Evaluate(qm.data(), g.data(), &rm);
    const double fd = -(rp.energy - rm.energy) / (2 * h);
    ASSERT_NEAR(f[k], fd, 1e-5 * fmax) << "component " << k;
  }
}

TEST_P(FieldLaws, NewtonsThirdLaw) {
  const ContactLaw law = Law(GetParam());
  const Packing p = Disordered(11);
  const FieldEval fe = EvaluateField(p, law);
  Vec3 total = Vec3::Zero();
  double scale = 0.0;
  for (const Vec3& f : fe.force) total += f, scale += f.norm();
  EXPECT_LE(total.norm(), 1e-14 * scale);
}

INSTANTIATE_TEST_SUITE_P(Laws, FieldLaws, ::testing::Values(0, 1, 2),
                         [](const ::testing::TestParamInfo<int>& i) {
                           return std::string(i.param == 0 ? "Hertz" : i.param == 1 ? "Harmonic" : "Alpha25");
                         });

TEST(ForceField, FccAnalyticPressure) {
  // 12 contacts per grain at distance r = a / sqrt(2): p = (1/3V) sum_c F r = 2 N F(delta) r / V.
  const double a = 2.0 * std::sqrt(2.0) * kR0 * (1.0 - 2e-3);
  const Packing p = testing_support::Fcc(4, a, kR0, 0.0);
  const ContactLaw law;
  const FieldEval fe = EvaluateField(p, law);
  const double r = a / std::sqrt(2.0), delta = 2 * kR0 - r;
  const double F = HertzEvaluator(EffectiveYoungModulus(law.material), kR0 / 2).Force(delta);
  const double pa = 2.0 * p.size() * F * r / p.box.Volume();
  EXPECT_EQ(fe.r.contacts, 6 * p.size());
  const Mat3 s = fe.r.Virial() / p.box.Volume();
  EXPECT_NEAR(s.trace() / 3, pa, 1e-12 * pa);
  EXPECT_NEAR(s(0, 0), pa, 1e-12 * pa);
  EXPECT_NEAR(s(0, 1), 0.0, 1e-12 * pa);
  for (const Vec3& f : fe.force) EXPECT_LE(f.norm(), 1e-10 * F);  // round-off: k eps |x| ~ 1e-12 F
}

TEST(ForceField, OrderIsAPermutationAndRoundTrips) {
  const Packing p = Disordered(5);
  SoftForceField ff(p, ContactLaw{}, 0.3 * kR0);
  std::vector<int> seen(p.size(), 0);
  for (std::size_t k : ff.order()) ++seen[k];
  for (int s : seen) EXPECT_EQ(s, 1);
  std::vector<double> q(3 * p.size());
  ff.Gather(p.position, q.data());
  std::vector<Vec3> back;
  ff.Scatter(q.data(), &back);
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_EQ(back[i], p.position[i]);
}

TEST(ForceField, RebuildKeepsTheResultAfterMoves) {
  // Moving grains beyond skin/2 forces a rebuild; the result equals a fresh field's.
  Packing p = Disordered(9);
  SoftForceField ff(p, ContactLaw{}, 0.05 * kR0);
  Rng rng(3);
  for (Vec3& x : p.position) x += 0.04 * kR0 * Vec3(rng.Normal(), rng.Normal(), rng.Normal());
  std::vector<double> q(3 * p.size()), f(3 * p.size());
  ff.Gather(p.position, q.data());
  EXPECT_TRUE(ff.Update(q.data()));
  ForceFieldResult r;
  ff.Evaluate(q.data(), f.data(), &r);
  const EnergyResult ref = Reference(p, ContactLaw{});
  EXPECT_EQ(r.contacts, ref.n_contacts);
  EXPECT_NEAR(r.energy, ref.energy, 1e-13 * ref.energy);
}

TEST(ForceField, ListHoldsEveryPairWithinTheSearchRadiusOnce) {
  // Grains unwrapped by up to 60 box lengths (the images of the list are small integers): the
  // list has exactly the pairs a brute-force minimum-image search finds within R_i + R_j + skin,
  // and the forces are the reference loop's (to 1e-13 of the largest, since the differences of
  // the unwrapped coordinates round differently).
  for (int cells : {4, 11}) {  // 256 grains and 5324 (a cell list of 4 and of 11 cells a side)
    Packing p = Disordered(13, cells);
    Rng rng(17);
    for (std::size_t i = 0; i < p.size(); i += 3)
      for (int k = 0; k < 3; ++k) p.position[i] += std::floor(rng.Uniform(-60, 60)) * p.box.h().col(k);
    const double skin = 0.3 * kR0;
    std::size_t brute = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      for (std::size_t j = i + 1; j < p.size(); ++j) {
        const double rc = p.radius[i] + p.radius[j] + skin;
        brute += p.box.MinimumImage(p.position[j] - p.position[i]).squaredNorm() < rc * rc ? 1 : 0;
      }
    const SoftForceField ff(p, ContactLaw{}, skin);
    EXPECT_EQ(ff.list_size(), brute) << cells << " cells";
    const EnergyResult ref = Reference(p, ContactLaw{});
    const FieldEval fe = EvaluateField(p, ContactLaw{});
    EXPECT_EQ(fe.r.contacts, ref.n_contacts);
    double fscale = 0.0;
    for (const Vec3& f : ref.force) fscale = std::max(fscale, f.norm());
    for (std::size_t i = 0; i < p.size(); ++i)
      ASSERT_LE((fe.force[i] - ref.force[i]).norm(), 1e-13 * fscale) << "grain " << i;
  }
}

// Two grains: the normal force of the soft loop (its sum of normal forces), of HertzEvaluator
// and of the DEM's pair loop at the start of a run (RunDem with 0 steps: forces from the state)
// are the same double, bit for bit.
TEST(ForceField, HertzKernelIsBitIdenticalToTheDemPairForce) {
  const Material mat;
  Rng rng(17);
  for (int trial = 0; trial < 20; ++trial) {
    const double ri = kR0 * (1.0 + 0.2 * rng.Uniform()), rj = kR0 * (1.0 + 0.2 * rng.Uniform());
    const double gap = -(1e-5 + 1e-2 * rng.Uniform()) * kR0;  // an overlap
    State s;
    s.packing.box = Box::Cubic(20 * kR0);
    s.packing.radius = {ri, rj};
    const Vec3 c(10 * kR0, 10 * kR0, 10 * kR0);
    Vec3 u(rng.Normal(), rng.Normal(), rng.Normal());
    u.normalize();
    s.packing.position = {c, c + (ri + rj + gap) * u};
    // Soft loop.
    SoftForceField ff(s.packing, ContactLaw{}, 0.3 * kR0);
    std::vector<double> q(6), f(6);
    ff.Gather(s.packing.position, q.data());
    ForceFieldResult r;
    ff.Evaluate(q.data(), f.data(), &r);
    ASSERT_EQ(r.contacts, 1u);
    // HertzEvaluator (the stiffness matrix's evaluator).
    const Vec3 d = s.packing.position[1] - s.packing.position[0];
    const double delta = (ri + rj) - std::sqrt(d.squaredNorm());
    NormalResponse nr;
    HertzEvaluator(EffectiveYoungModulus(mat), EffectiveRadius(ri, rj)).Evaluate(delta, &nr);
    // DEM.
    DemOptions o;
    o.steps = 0;
    const DemSummary ds = RunDem(o, mat, s);
    ASSERT_EQ(s.contacts.size(), 1u) << ds.message;
    const double fd = s.contacts[0].normal_force;
    EXPECT_EQ(std::memcmp(&r.sum_normal_force, &nr.force, sizeof(double)), 0)
        << r.sum_normal_force << " vs " << nr.force;
    EXPECT_EQ(std::memcmp(&fd, &nr.force, sizeof(double)), 0) << fd << " vs " << nr.force;
  }
}

// Threads: forces, diag, energy, virial and every other result field are the same bits for
// 1, 2, 3 and 4 threads, on a Hertz and a harmonic packing (N = 1372 and 864), before and after
// a list rebuild; and they agree with the reference loop (so the compared numbers are real).
// (One thread is the serial loop itself: the same code without chunks.)
bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

struct ThreadedEval {
  ForceFieldResult r;
  std::vector<double> f, diag;
};

// Evaluates at the packing's positions, then moves every grain (beyond skin/2: a rebuild) and
// evaluates again.
std::vector<ThreadedEval> EvaluateWithThreads(const Packing& p, const ContactLaw& law, int threads) {
  SoftForceField ff(p, law, 0.1 * kR0, threads);
  EXPECT_EQ(ff.threads(), threads);
  const std::size_t n = p.size();
  std::vector<double> q(3 * n);
  ff.Gather(p.position, q.data());
  std::vector<ThreadedEval> out(2);
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      Rng rng(21);
      for (double& v : q) v += 0.06 * kR0 * rng.Normal();
      EXPECT_TRUE(ff.Update(q.data()));
    }
    ThreadedEval& e = out[pass];
    e.f.assign(3 * n, -1.0);
    e.diag.assign(n, -1.0);
    ff.Evaluate(q.data(), e.f.data(), &e.r, e.diag.data());
  }
  return out;
}

// Both passes of two EvaluateWithThreads runs: the same bits (result struct, forces, diag).
void ExpectSameBits(const std::vector<ThreadedEval>& a, const std::vector<ThreadedEval>& b) {
  for (int pass = 0; pass < 2; ++pass) {
    ASSERT_GT(a[pass].r.contacts, 0u);
    EXPECT_EQ(std::memcmp(&a[pass].r, &b[pass].r, sizeof a[pass].r), 0)
        << "energy " << a[pass].r.energy << " vs " << b[pass].r.energy;
    EXPECT_TRUE(a[pass].f == b[pass].f) << "forces, pass " << pass;
    EXPECT_TRUE(a[pass].diag == b[pass].diag) << "diag, pass " << pass;
  }
}

class FieldThreads : public ::testing::TestWithParam<int> {};

TEST_P(FieldThreads, EveryResultIsBitIdenticalForOneToFourThreads) {
  const ContactLaw law = Law(GetParam());
  // Hertz: 5324 grains (the branch-free staging loop of long lists); harmonic: 864.
  const Packing p = Disordered(4, GetParam() == 0 ? 11 : 6);
  const EnergyResult ref = Reference(p, law);
  const std::vector<ThreadedEval> one = EvaluateWithThreads(p, law, 1);
  ASSERT_GT(one[0].r.contacts, 3 * p.size());
  EXPECT_EQ(one[0].r.contacts, ref.n_contacts);
  EXPECT_NEAR(one[0].r.energy, ref.energy, 1e-13 * ref.energy);
  EXPECT_GT(one[1].r.contacts, 0u);
  EXPECT_NE(one[1].r.energy, one[0].r.energy);
  for (int threads : {2, 3, 4}) {
    const std::vector<ThreadedEval> t = EvaluateWithThreads(p, law, threads);
    for (int pass = 0; pass < 2; ++pass) {
      const ForceFieldResult &a = one[pass].r, &b = t[pass].r;
      SCOPED_TRACE("threads " + std::to_string(threads) + ", pass " + std::to_string(pass));
      EXPECT_EQ(a.contacts, b.contacts);
      EXPECT_TRUE(SameBits(a.energy, b.energy)) << a.energy << " vs " << b.energy;
      for (int k = 0; k < 6; ++k) EXPECT_TRUE(SameBits(a.virial[k], b.virial[k])) << "virial " << k;
      EXPECT_TRUE(SameBits(a.sum_normal_force, b.sum_normal_force));
      EXPECT_TRUE(SameBits(a.max_stiffness, b.max_stiffness));
      EXPECT_TRUE(SameBits(a.sum_overlap, b.sum_overlap));
      EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0);  // (the struct has no padding: all of it)
      ASSERT_EQ(t[pass].f.size(), one[pass].f.size());
      EXPECT_EQ(std::memcmp(t[pass].f.data(), one[pass].f.data(), t[pass].f.size() * sizeof(double)), 0);
      EXPECT_EQ(std::memcmp(t[pass].diag.data(), one[pass].diag.data(), t[pass].diag.size() * sizeof(double)), 0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Laws, FieldThreads, ::testing::Values(0, 1),
                         [](const ::testing::TestParamInfo<int>& i) {
                           return std::string(i.param == 0 ? "Hertz" : "Harmonic");
                         });

// A tiny packing (32 grains, 4 threads: chunks of a few grains, most pairs crossing) and the
// validation.
TEST(ForceField, ThreadsOnATinyPackingAndValidation) {
  const Packing p = Disordered(8, 2);
  ASSERT_EQ(p.size(), 32u);
  const std::vector<ThreadedEval> one = EvaluateWithThreads(p, ContactLaw{}, 1);
  const std::vector<ThreadedEval> four = EvaluateWithThreads(p, ContactLaw{}, 4);
  ASSERT_GT(one[0].r.contacts, 0u);
  EXPECT_EQ(std::memcmp(&one[0].r, &four[0].r, sizeof one[0].r), 0);
  EXPECT_EQ(std::memcmp(one[0].f.data(), four[0].f.data(), one[0].f.size() * sizeof(double)), 0);
  for (int bad : {0, -1, 257}) {
    try {
      SoftForceField ff(p, ContactLaw{}, 0.1 * kR0, bad);
      ADD_FAILURE() << "no throw for threads = " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("threads must be in [1, 256]"), std::string::npos) << e.what();
    }
  }
}

// The Hertz terms four contacts at a time (AVX2) and two at a time (SSE2): every result the
// same bits, on 32 and 5324 grains (the short-list and the branch-free staging loops), before
// and after a rebuild, with 1 and 2 threads (the chunks' incoming pairs have their own batches).
TEST(ForceField, WideHertzTermsGiveTheSameBits) {
  const bool before = vec::SetWide(true);
  if (!vec::SetWide(true)) {
    vec::SetWide(before);
    GTEST_SKIP() << "no AVX2 on this CPU: only the SSE2 form runs";
  }
  for (int cells : {2, 11})
    for (int threads : {1, 2}) {
      SCOPED_TRACE("cells " + std::to_string(cells) + ", threads " + std::to_string(threads));
      const Packing p = Disordered(9, cells);
      std::vector<ThreadedEval> e[2];
      for (int wide = 0; wide < 2; ++wide) {
        vec::SetWide(wide == 1);
        e[wide] = EvaluateWithThreads(p, ContactLaw{}, threads);
      }
      ExpectSameBits(e[0], e[1]);
    }
  vec::SetWide(before);
}

// Pair classes (the constants of a pair looked up by the radii of its two grains when the radii
// take at most 15 values) against the per-pair constants: bidisperse (the paper's 1.4 ratio) and
// twelve radii, Hertz and harmonic, 1 and 2 threads, before and after a rebuild, on 32 and 5324
// grains: every result the same bits.
TEST(ForceField, PairClassesGiveTheSameBits) {
  for (int radii : {2, 12})
    for (int law : {0, 1})
      for (int cells : {2, 11})
        for (int threads : {1, 2}) {
          SCOPED_TRACE("radii " + std::to_string(radii) + ", law " + std::to_string(law) + ", cells " +
                       std::to_string(cells) + ", threads " + std::to_string(threads));
          Packing p = Disordered(5, cells);
          for (std::size_t i = 0; i < p.size(); ++i)
            p.radius[i] = kR0 * (radii == 2 ? (i % 3 == 0 ? 1.0 : 1.0 / 1.4) : 1.0 - 2e-3 * double(i % radii));
          std::vector<ThreadedEval> e[2];
          for (int classes = 0; classes < 2; ++classes) {
            const bool before = SoftForceField::AllowPairClasses(classes == 1);
            e[classes] = EvaluateWithThreads(p, Law(law), threads);
            SoftForceField::AllowPairClasses(before);
          }
          ExpectSameBits(e[0], e[1]);
        }
}

// The adaptive skin: two fields of the same grains, built with skins 0.02 R and 0.5 R, follow the
// same trajectory (every grain moved each evaluation, so the thin list is rebuilt often; then
// still, so a widened skin narrows again): every result is the same bits, the skins grow up to
// 8 times the constructor's and come back to it, and in a box that is too small for the widest
// skin the skin stops at what the box allows (and narrows when the box shrinks).
TEST(ForceField, TheAdaptiveSkinChangesNoResult) {
  for (int cells : {2, 6}) {
    SCOPED_TRACE("cells " + std::to_string(cells));
    Packing p = Disordered(11, cells);
    const std::size_t n = p.size();
    const double base[2] = {0.02 * kR0, 0.5 * kR0};
    SoftForceField ff[2] = {SoftForceField(p, ContactLaw{}, base[0]), SoftForceField(p, ContactLaw{}, base[1])};
    const double fit = 0.5 * p.box.PerpendicularWidths().minCoeff() - 2.0 * p.MaxRadius();
    std::vector<double> q(3 * n), f[2] = {std::vector<double>(3 * n), std::vector<double>(3 * n)};
    ff[0].Gather(p.position, q.data());
    double widest[2] = {0.0, 0.0};
    Rng rng(5);
    auto step = [&](double move, const Vec3* box) {
      for (double& v : q) v += move * rng.Normal();
      ForceFieldResult r[2];
      for (int k = 0; k < 2; ++k) {
        if (box) ff[k].SetBoxLengths(*box);
        ff[k].Update(q.data());
        ff[k].Evaluate(q.data(), f[k].data(), &r[k]);
        widest[k] = std::max(widest[k], ff[k].skin());
        ASSERT_LE(ff[k].skin(), std::max(base[k], fit) * (1 + 1e-12));
      }
      ASSERT_GT(r[0].contacts, 0u);
      ASSERT_EQ(std::memcmp(&r[0], &r[1], sizeof r[0]), 0) << r[0].energy << " vs " << r[1].energy;
      ASSERT_TRUE(f[0] == f[1]);
    };
    for (int t = 0; t < 300; ++t) step(0.02 * kR0, nullptr);  // the thin list lasts a step or two
    EXPECT_GT(ff[0].builds(), ff[1].builds());
    EXPECT_GE(widest[0], 4.0 * base[0]);
    EXPECT_LE(widest[0], 8.0 * base[0] * (1 + 1e-12));
    if (cells == 2) {  // 2.83 R half width: the 0.5 R skin may grow to 0.83 R, not to 1 R
      EXPECT_LE(fit, 0.9 * kR0);
      EXPECT_EQ(widest[1], fit);
      const Vec3 smaller = p.box.Lengths() * 0.995;  // fit 0.81 R: the skin narrows to it
      const double fit2 = 0.5 * smaller.minCoeff() - 2.0 * p.MaxRadius();
      ASSERT_GT(ff[1].skin(), fit2);
      step(0.0, &smaller);
      EXPECT_LE(ff[1].skin(), fit2 * (1 + 1e-12));
    }
    for (int t = 0; t < 3000; ++t) step(0.0, nullptr);  // still: every skin back to its constructor's
    EXPECT_EQ(ff[0].skin(), base[0]);
    EXPECT_EQ(ff[1].skin(), base[1]);
  }
}

}  // namespace
}  // namespace jampack
