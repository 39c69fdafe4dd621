// Soft-sphere energy oracles: forces = -grad U and virial stress = -(1/V) dU/d(strain) by
// finite differences on a disordered overlapping packing (Hertz and O'Hern laws), the FCC
// crystal's analytic pressure, Newton's third law, the contact list and its periodic shifts.
#include "jampack/soft/energy.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"

#include "support/lattice.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace jampack {
namespace {

const double kR0 = 1e-4;  // grain radius [m]

// FCC crystal of cells^3 cubic cells (4 grains each), lattice constant a [m], radius R.
Packing Fcc(int cells, double a, double R) { return testing_support::Fcc(cells, a, R, 0.0); }

// A disordered overlapping packing, 108 grains: FCC compressed so that the mean nearest-neighbour
// overlap is 2e-3 R0, then radii varied by +-5e-4 and positions by ~5e-4 R0 (so overlaps range
// over ~(0..4)e-3 R0 and some pairs open), translated randomly, some grains unwrapped by whole
// box lengths.
Packing DisorderedPacking(std::uint64_t seed) {
  Packing p = Fcc(3, 2.0 * std::sqrt(2.0) * kR0 * (1.0 - 1e-3), kR0);
  Rng rng(seed);
  const Vec3 shift = p.box.h() * Vec3(rng.Uniform(), rng.Uniform(), rng.Uniform());
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.radius[i] *= 1.0 + 5e-4 * rng.Uniform(-1, 1);
    p.position[i] += shift + 5e-4 * kR0 * Vec3(rng.Normal(), rng.Normal(), rng.Normal());
    if (i % 5 == 0) p.position[i] -= p.box.h().col(i % 3);
  }
  return p;
}

ContactLaw Hertz() { return ContactLaw{}; }  // seed glass
ContactLaw OHern(double alpha) {
  ContactLaw law;
  law.kind = ContactLaw::kHarmonic;
  law.epsilon = 1e-6;  // J
  law.alpha = alpha;
  return law;
}

double Energy(const Packing& p, const ContactLaw& law) {
  VerletList v(0.1 * kR0);
  v.Build(p);
  return ComputeEnergy(p, law, v, false).energy;
}

double MaxNorm(const std::vector<Vec3>& f) {
  double m = 0.0;
  for (const Vec3& v : f) m = std::max(m, v.norm());
  return m;
}

class EnergyLaws : public ::testing::TestWithParam<int> {
 protected:
  ContactLaw Law() const { return GetParam() == 0 ? Hertz() : OHern(GetParam() == 1 ? 2.0 : 2.5); }
};

TEST_P(EnergyLaws, ForcesAreMinusGradientOfEnergy) {
  Packing p = DisorderedPacking(7);
  const ContactLaw law = Law();
  VerletList v(0.1 * kR0);
  v.Build(p);
  const EnergyResult res = ComputeEnergy(p, law, v);
  ASSERT_GT(res.n_contacts, 3 * p.size());
  EXPECT_GT(res.max_overlap, 1e-3);
  EXPECT_LT(res.max_overlap, 1e-2);
  ASSERT_EQ(res.force.size(), p.size());
  const double fmax = MaxNorm(res.force);
  ASSERT_GT(fmax, 0.0);
  const double h = 1e-11;  // [m], 1e-4 of a typical overlap
  double worst = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (int b = 0; b < 3; ++b) {
      const double x0 = p.position[i][b];
      p.position[i][b] = x0 + h;
      const double xp = p.position[i][b];
      const double up = ComputeEnergy(p, law, v, false).energy;
      p.position[i][b] = x0 - h;
      const double xm = p.position[i][b];
      const double um = ComputeEnergy(p, law, v, false).energy;
      p.position[i][b] = x0;
      const double f_fd = -(up - um) / (xp - xm);  // exact step actually taken
      worst = std::max(worst, std::abs(f_fd - res.force[i][b]));
    }
  EXPECT_LE(worst, 1e-6 * fmax) << "max |F_fd - F| = " << worst << ", max |F| = " << fmax;
}

TEST_P(EnergyLaws, PressureIsMinusDerivativeOfEnergyWithVolume) {
  const Packing p = DisorderedPacking(8);
  const ContactLaw law = Law();
  VerletList v(0.1 * kR0);
  v.Build(p);
  const EnergyResult res = ComputeEnergy(p, law, v);
  ASSERT_GT(res.pressure, 0.0) << "compressed packing must have positive pressure";
  EXPECT_NEAR(res.pressure, res.stress.trace() / 3.0, 1e-14 * res.pressure);
  EXPECT_LE((res.stress - res.stress.transpose()).cwiseAbs().maxCoeff(), 1e-12 * res.pressure);

  const double eps = 1e-8;
  auto scaled = [&](double lambda) {  // isotropic affine strain of box and positions
    Packing q = p;
    q.box = Box::FromMatrix(p.box.h() * lambda);
    for (Vec3& x : q.position) x *= lambda;
    return q;
  };
  const Packing qp = scaled(1 + eps), qm = scaled(1 - eps);
  const double p_fd = -(Energy(qp, law) - Energy(qm, law)) / (qp.box.Volume() - qm.box.Volume());
  EXPECT_NEAR(p_fd, res.pressure, 1e-6 * res.pressure);

  // Each diagonal component: sigma_bb = -(1/V) dU/d(eps_bb) under uniaxial affine strain.
  for (int b = 0; b < 3; ++b) {
    auto stretched = [&](double lambda) {
      Packing q = p;
      Mat3 h = p.box.h();
      h(b, b) *= lambda;
      q.box = Box::FromMatrix(h);
      for (Vec3& x : q.position) x[b] *= lambda;
      return q;
    };
    const double s_fd =
        -(Energy(stretched(1 + eps), law) - Energy(stretched(1 - eps), law)) / (2 * eps) / p.box.Volume();
    EXPECT_NEAR(s_fd, res.stress(b, b), 1e-6 * res.pressure) << "component " << b;
  }
}

TEST_P(EnergyLaws, NewtonsThirdLaw) {
  const Packing p = DisorderedPacking(9);
  VerletList v(0.1 * kR0);
  v.Build(p);
  const EnergyResult res = ComputeEnergy(p, Law(), v);
  Vec3 total = Vec3::Zero();
  for (const Vec3& f : res.force) total += f;
  const double fmax = MaxNorm(res.force);
  ASSERT_GT(fmax, 0.0);
  EXPECT_LE(total.norm(), 1e-12 * fmax) << "total force " << total.transpose();
}

INSTANTIATE_TEST_SUITE_P(Laws, EnergyLaws, ::testing::Values(0, 1, 2));

// FCC, nearest neighbours, Hertz: a = a0 (1 - e) with a0 = 2 sqrt2 R (touching), so r = a/sqrt2
// = 2R(1 - e), delta = 2Re, F_n = (4/3) E* sqrt(R/2) delta^(3/2) = (8/3) E* R^2 e^(3/2).
// p = (1/V) (1/3) sum_c F_n r with 6 contacts per grain and V = a^3/4 per grain:
// p = 8 F_n r / a^3 = (4 sqrt2 / 3) E* e^(3/2) / (1 - e)^2.
TEST(Energy, FccHertzAnalyticPressure) {
  const Material m;
  const double es = EffectiveYoungModulus(m);
  for (double e : {1e-4, 1e-3, 1e-2}) {
    const double a = 2.0 * std::sqrt(2.0) * kR0 * (1.0 - e);
    const Packing p = Fcc(3, a, kR0);
    VerletList v(0.05 * kR0);
    v.Build(p);
    const EnergyResult res = ComputeEnergy(p, Hertz(), v);
    const double p_exact = 4.0 * std::sqrt(2.0) / 3.0 * es * std::pow(e, 1.5) / ((1 - e) * (1 - e));
    EXPECT_NEAR(res.pressure, p_exact, 1e-10 * p_exact) << "strain " << e;
    // The same from the brief's form, p = 8 F_n r / a^3.
    const double r = a / std::sqrt(2.0), fn = HertzEvaluator(es, kR0 / 2).Force(2 * kR0 - r);
    EXPECT_NEAR(res.pressure, 8 * fn * r / (a * a * a), 1e-10 * p_exact);
    EXPECT_EQ(res.n_contacts, 6 * p.size());
    EXPECT_NEAR(res.max_overlap, 2 * e, 1e-9 * e);
    for (int b = 0; b < 3; ++b) {
      EXPECT_NEAR(res.stress(b, b), p_exact, 1e-10 * p_exact);
      for (int c = 0; c < 3; ++c) {
        if (c != b) { EXPECT_NEAR(res.stress(b, c), 0.0, 1e-12 * p_exact); }
      }
    }
    EXPECT_LE(MaxNorm(res.force), 1e-10 * fn) << "crystal is in equilibrium";
    // Energy: 6N contacts, each (8/15) E* sqrt(R*) delta^(5/2).
    const double u_exact = 6.0 * static_cast<double>(p.size()) * HertzEvaluator(es, kR0 / 2).Energy(2 * kR0 * e);
    EXPECT_NEAR(res.energy, u_exact, 1e-10 * u_exact);
  }
}

TEST(Energy, FccHarmonicAnalyticPressure) {
  const double e = 1e-3, a = 2.0 * std::sqrt(2.0) * kR0 * (1.0 - e), r = a / std::sqrt(2.0);
  const Packing p = Fcc(3, a, kR0);
  VerletList v(0.05 * kR0);
  v.Build(p);
  const ContactLaw law = OHern(2.0);
  const EnergyResult res = ComputeEnergy(p, law, v);
  const double sigma = 2 * kR0, fn = law.epsilon / sigma * (1 - r / sigma);  // F = (eps/sigma)(delta/sigma)
  const double p_exact = 8 * fn * r / (a * a * a);
  EXPECT_NEAR(res.pressure, p_exact, 1e-10 * p_exact);
}

TEST(Energy, ContactListAndShifts) {
  const Packing p = DisorderedPacking(10);
  VerletList v(0.1 * kR0);
  v.Build(p);
  const EnergyResult res = ComputeEnergy(p, Hertz(), v);
  ASSERT_EQ(res.contacts.size(), res.n_contacts);
  // Brute-force overlap count.
  std::size_t count = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j)
      if (p.box.MinimumImage(p.position[j] - p.position[i]).norm() < p.radius[i] + p.radius[j]) ++count;
  EXPECT_EQ(res.n_contacts, count);
  double fmax = 0.0, omax = 0.0;
  bool some_shift = false;
  for (const PairContact& c : res.contacts) {
    ASSERT_LT(c.i, c.j);
    const Vec3 image = p.position[c.j] + p.box.h() * c.shift;
    EXPECT_LE((image - p.position[c.i] - c.branch).norm(), 1e-15 * p.box.Lengths().maxCoeff());
    for (int k = 0; k < 3; ++k) EXPECT_EQ(c.shift[k], std::round(c.shift[k]));
    some_shift = some_shift || c.shift.squaredNorm() > 0;
    EXPECT_NEAR(c.branch.norm(), p.radius[c.i] + p.radius[c.j] - c.overlap, 1e-15 * kR0);
    EXPECT_GT(c.overlap, 0.0);
    const HertzEvaluator h(EffectiveYoungModulus(Material{}), EffectiveRadius(p.radius[c.i], p.radius[c.j]));
    EXPECT_NEAR(c.normal_force, h.Force(c.overlap), 1e-14 * c.normal_force);
    EXPECT_NEAR(c.stiffness, h.NormalStiffness(c.overlap), 1e-14 * c.stiffness);
    fmax = std::max(fmax, c.normal_force);
    omax = std::max(omax, 2 * c.overlap / (p.radius[c.i] + p.radius[c.j]));
  }
  EXPECT_TRUE(some_shift) << "test packing should have contacts across the boundary";
  EXPECT_DOUBLE_EQ(res.max_overlap, omax);
  const std::vector<Contact> net = ToContacts(res);
  ASSERT_EQ(net.size(), res.contacts.size());
  for (std::size_t k = 0; k < net.size(); ++k) {
    EXPECT_EQ(net[k].i, static_cast<Index>(res.contacts[k].i));
    EXPECT_EQ(net[k].j, static_cast<Index>(res.contacts[k].j));
    EXPECT_EQ(net[k].shift, res.contacts[k].shift);
    EXPECT_EQ(net[k].normal_force, res.contacts[k].normal_force);
    EXPECT_EQ(net[k].tangential, Vec3::Zero());
  }
  // Without contacts requested: same figures, empty list.
  const EnergyResult lean = ComputeEnergy(p, Hertz(), v, false);
  EXPECT_TRUE(lean.contacts.empty());
  EXPECT_EQ(lean.energy, res.energy);
  EXPECT_EQ(lean.n_contacts, res.n_contacts);
}

TEST(Energy, WrappingDoesNotChangeAnything) {
  const Packing p = DisorderedPacking(11);
  Packing w = p;
  for (Vec3& x : w.position) x = w.box.Wrap(x);
  const EnergyResult a = ComputeEnergy(p, Hertz(), [&] { VerletList v(0.1 * kR0); v.Build(p); return v; }());
  const EnergyResult b = ComputeEnergy(w, Hertz(), [&] { VerletList v(0.1 * kR0); v.Build(w); return v; }());
  EXPECT_NEAR(a.energy, b.energy, 1e-12 * a.energy);
  EXPECT_NEAR(a.pressure, b.pressure, 1e-12 * a.pressure);
  EXPECT_EQ(a.n_contacts, b.n_contacts);
}

TEST(Energy, RejectsStaleListAndBadLaw) {
  Packing p = DisorderedPacking(12);
  VerletList v(0.1 * kR0);
  v.Build(p);
  Packing q = p;
  q.box = p.box.Scaled(1.0 - 1e-6);
  EXPECT_THROW(ComputeEnergy(q, Hertz(), v), Error);
  q = p;
  q.position[5] += Vec3(0.051 * kR0, 0, 0);
  EXPECT_THROW(ComputeEnergy(q, Hertz(), v), Error);
  ContactLaw bad = OHern(1.0);
  EXPECT_THROW(ComputeEnergy(p, bad, v), Error);
  bad = Hertz();
  bad.material.poisson = 0.7;
  EXPECT_THROW(ComputeEnergy(p, bad, v), Error);
  std::string why;
  EXPECT_TRUE(Hertz().IsValid(&why)) << why;
  EXPECT_TRUE(OHern(2.5).IsValid(&why)) << why;
}

}  // namespace
}  // namespace jampack
