// Uniaxial compression (CompressUniaxial: z strained only, target sigma_zz) oracles:
//  - a perfect FCC Hertz crystal, pre-compressed isotropically so that all 12 bonds carry load,
//    strained along the cube axis z: the bond overlaps are analytic (derived below), so are
//    sigma_zz(eps) and sigma_xx(eps). The protocol reaches the target sigma_zz to 1e-6 relative,
//    at the strain where the analytic sigma_zz equals the target, and its sigma_xx = sigma_yy is
//    the analytic value at that strain to 1e-9; both compression (eps > 0) and stretching
//    (eps < 0, target below the input's sigma_zz);
//  - a random jammed Hertz packing (N = 256, relaxed at p = 1e5 Pa) reaches sigma_zz = 2e5 Pa to
//    1e-6 with Lx, Ly unchanged bit for bit, residual < 1e-10, and the contact network
//    reproducing the summary's sigma_zz;
//  - a small uniaxial step of that packing changes sigma_xx, sigma_yy, sigma_zz by the relaxed
//    stiffness C_i,zz eps of the stiffness-matrix path (moduli.h) to 1e-3 (two paths);
//  - ScaleZTo scales Lz and z only;
//  - invalid options and inputs throw Error with a message that names the problem; a target
//    beyond phi = 0.9 ends kFailure.
#include "jampack/soft/protocols.h"
#include "jampack/stiffness/moduli.h"

#include "jampack/core/error.h"
#include "jampack/core/rng.h"

#include "support/expect_error.h"
#include "support/lattice.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>

namespace jampack {
namespace {

const double kR = 1e-4;  // [m]

// cells^3 cubic cells of an FCC lattice, constant a, cube axes along x, y, z.
Packing Fcc(int cells, double a, double R) { return testing_support::Fcc(cells, a, R); }

void Print(const CompressionSummary& s) {
  std::printf("  %s\n  %s\n", s.BriefReport().c_str(), s.message.c_str());
}

// FCC (constant a, 4 grains per cubic cell) under the uniaxial strain z -> s z, s = Lz/Lz0 =
// 1 - eps. Of the 12 nearest-neighbour bonds (a/2)(+-1, +-1, 0), (a/2)(+-1, 0, +-1),
// (a/2)(0, +-1, +-1):
//   4 in the xy plane keep their length r_xy = a/sqrt(2) and force F_xy = F(2R - r_xy);
//   8 with a z component become (a/2)(+-1, 0, +-s), (a/2)(0, +-1, +-s), of length
//     r_z = (a/2) sqrt(1 + s^2) and force F_z = F(2R - r_z) (0 once open),
// with F(delta) = (4/3) E* sqrt(R/2) delta^(3/2). Every grain is a centre of inversion, so no
// grain feels a net force and nothing relaxes. Virial sigma_ab = (1/V) sum_bonds F d_a d_b / r
// with 6 bonds per grain and volume v = a^3 s / 4 per grain:
//   sigma_zz = (1/v) [4 F_z (a s/2)^2 / r_z]                       = F_z a^2 s^2 / (v r_z)
//   sigma_xx = (1/v) [2 F_xy (a/2)^2 / r_xy + 2 F_z (a/2)^2 / r_z] = (F_xy a/sqrt(2) + F_z a^2/(2 r_z)) / v
// = sigma_yy, off-diagonal 0. At s = 1 both are 4 sqrt(2) F / a^2 (the isotropic pressure).
struct FccUniaxial {
  double a, estar;
  double F(double delta) const {
    return delta > 0.0 ? 4.0 / 3.0 * estar * std::sqrt(kR / 2.0) * std::pow(delta, 1.5) : 0.0;
  }
  double Rz(double s) const { return 0.5 * a * std::sqrt(1.0 + s * s); }
  double V(double s) const { return a * a * a * s / 4.0; }
  double SigmaZz(double s) const { return F(2.0 * kR - Rz(s)) * a * a * s * s / (V(s) * Rz(s)); }
  double SigmaXx(double s) const {
    const double rxy = a / std::sqrt(2.0);
    return (F(2.0 * kR - rxy) * a / std::sqrt(2.0) + F(2.0 * kR - Rz(s)) * a * a / (2.0 * Rz(s))) / V(s);
  }
  // s with SigmaZz(s) = target, by bisection (SigmaZz decreases with s).
  double Solve(double target) const {
    double lo = 0.5, hi = 1.5;  // SigmaZz(lo) > target > SigmaZz(hi) for the targets below
    for (int k = 0; k < 200; ++k) {
      const double mid = 0.5 * (lo + hi);
      (SigmaZz(mid) > target ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  }
};

TEST(Uniaxial, FccMatchesAnalyticStresses) {
  const double pre = 1e-3 * kR;  // isotropic pre-compression: overlap on all 12 bonds
  const double a = std::sqrt(2.0) * (2.0 * kR - pre);
  const int cells = 3;
  CompressUniaxialOptions o;
  const FccUniaxial fcc{a, EffectiveYoungModulus(o.law.material)};
  const double sigma0 = fcc.SigmaZz(1.0);
  ASSERT_NEAR(fcc.SigmaXx(1.0) / sigma0, 1.0, 1e-11);  // two roundings of delta = 2R - r, delta/R = 1e-3
  std::printf("  input: isotropic p = %.9g Pa (delta/R = 1e-3 on every bond)\n", sigma0);
  // Compression to 6x the input sigma_zz, and stretching to 0.3x (the z bonds still closed).
  for (double factor : {6.0, 0.3}) {
    State st;
    st.packing = Fcc(cells, a, kR);
    const double lx = st.packing.box.h()(0, 0), ly = st.packing.box.h()(1, 1), lz0 = st.packing.box.h()(2, 2);
    const double phi0 = st.packing.PackingFraction();
    o.target_sigma_zz = factor * sigma0;
    const CompressionSummary s = CompressUniaxial(o, st);
    Print(s);
    ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
    EXPECT_TRUE(s.uniaxial);
    EXPECT_LE(std::abs(s.stress(2, 2) / o.target_sigma_zz - 1.0), 1e-6);
    // Box: Lx, Ly bit for bit, Lz = s Lz0, still orthorhombic.
    EXPECT_EQ(st.packing.box.h()(0, 0), lx);
    EXPECT_EQ(st.packing.box.h()(1, 1), ly);
    EXPECT_TRUE(st.packing.box.IsOrthorhombic());
    const double sz = st.packing.box.h()(2, 2) / lz0;
    EXPECT_NEAR(s.strain_zz, 1.0 - sz, 1e-15);
    EXPECT_NEAR(s.phi / (phi0 / sz), 1.0, 1e-14);
    // The stresses are the analytic ones at the strain found ...
    const double zz = fcc.SigmaZz(sz), xx = fcc.SigmaXx(sz);
    std::printf("  eps_zz = %.12e: sigma_zz %.12g (analytic %.12g), sigma_xx %.12g sigma_yy %.12g "
                "(analytic %.12g)\n", 1.0 - sz, s.stress(2, 2), zz, s.stress(0, 0), s.stress(1, 1), xx);
    EXPECT_NEAR(s.stress(2, 2) / zz, 1.0, 1e-9);
    EXPECT_NEAR(s.stress(0, 0) / xx, 1.0, 1e-9);
    EXPECT_NEAR(s.stress(1, 1) / xx, 1.0, 1e-9);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        if (i != j) {
          EXPECT_LT(std::abs(s.stress(i, j)), 1e-9 * zz);
        }
    // ... and that strain is the analytic root: |eps - eps*| within the stress tolerance
    // divided by the slope d sigma_zz / d eps.
    const double sstar = fcc.Solve(o.target_sigma_zz);
    const double h = 1e-7;
    const double slope = (fcc.SigmaZz(sstar - h) - fcc.SigmaZz(sstar + h)) / (2.0 * h);
    std::printf("  analytic root eps* = %.12e, |eps - eps*| = %.3e (bound %.3e)\n", 1.0 - sstar,
                std::abs(sz - sstar), 1.01e-6 * o.target_sigma_zz / slope);
    EXPECT_LE(std::abs(sz - sstar), 1.01e-6 * o.target_sigma_zz / slope + 1e-15);
    // Anisotropy: compressed along z, sigma_xx < sigma_zz; stretched, sigma_xx > sigma_zz.
    if (factor > 1.0) {
      EXPECT_GT(s.strain_zz, 0.0);
      EXPECT_LT(s.stress(0, 0), s.stress(2, 2));
    } else {
      EXPECT_LT(s.strain_zz, 0.0);
      EXPECT_GT(s.stress(0, 0), s.stress(2, 2));
    }
    EXPECT_EQ(s.contacts, 6u * 108u);  // all 12 bonds still in contact
    EXPECT_EQ(st.contacts.size(), s.contacts);
    EXPECT_LT(s.residual, 1e-10);
  }
}

// 256 equal spheres placed at random at phi = 0.55, relaxed below jamming, then compressed
// isotropically to p = 1e5 Pa (tolerance 1e-3): a random jammed Hertz packing.
State RandomJammed(int n, std::uint64_t seed) {
  State st;
  Packing& p = st.packing;
  const double L = std::cbrt(n * 4.0 / 3.0 * M_PI * kR * kR * kR / 0.55);
  p.box = Box::Cubic(L);
  Rng rng(seed);
  for (int i = 0; i < n; ++i) {
    p.radius.push_back(kR);
    p.position.push_back(Vec3(rng.Uniform(0, L), rng.Uniform(0, L), rng.Uniform(0, L)));
  }
  const MinimizerSummary m = Minimize(ProtocolMinimizerDefaults(), ContactLaw{}, p);
  EXPECT_EQ(m.termination, Termination::kConverged) << m.message;
  CompressToPressureOptions o;
  o.target_pressure = 1e5;
  o.max_step = 0.01;
  o.relative_tolerance = 1e-3;
  const CompressionSummary s = CompressToPressure(o, st);
  Print(s);
  EXPECT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_FALSE(s.unjammed);
  return st;
}

// sigma_zz recomputed from State::contacts: sum F_n d_z^2 / |d| / V, d = x_j + h s - x_i.
double SigmaZzFromContacts(const State& st) {
  double w = 0.0;
  for (const Contact& c : st.contacts) {
    const Vec3 d = st.packing.position[c.j] + st.packing.box.h() * c.shift - st.packing.position[c.i];
    w += c.normal_force * d.z() * d.z() / d.norm();
  }
  return w / st.packing.box.Volume();
}

TEST(Uniaxial, RandomJammedPackingReachesTarget) {
  State st = RandomJammed(256, 11);
  const Mat3 h0 = st.packing.box.h();
  const double phi0 = st.packing.PackingFraction();
  CompressUniaxialOptions o;
  o.target_sigma_zz = 2e5;
  const CompressionSummary s = CompressUniaxial(o, st);
  Print(s);
  for (const CompressionPoint& pt : s.history)
    std::printf("    phi %.10f  sigma_zz %.9g  sigma_xx %.9g  sigma_yy %.9g Pa  residual %.2g  iterations %lld\n",
                pt.phi, pt.stress(2, 2), pt.stress(0, 0), pt.stress(1, 1), pt.residual,
                static_cast<long long>(pt.iterations));
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_LE(std::abs(s.stress(2, 2) / o.target_sigma_zz - 1.0), 1e-6);
  EXPECT_LT(s.residual, 1e-10);
  EXPECT_FALSE(s.unjammed);
  // Only Lz changed: Lx, Ly and the off-diagonal entries bit for bit.
  const Mat3& h = st.packing.box.h();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      if (r != 2 || c != 2) {
        EXPECT_EQ(h(r, c), h0(r, c)) << "box entry (" << r << ", " << c << ")";
      }
  EXPECT_LT(h(2, 2), h0(2, 2));  // compressed
  EXPECT_NEAR(s.strain_zz, 1.0 - h(2, 2) / h0(2, 2), 1e-15);
  EXPECT_GT(s.strain_zz, 0.0);
  EXPECT_NEAR(s.phi / (phi0 * h0(2, 2) / h(2, 2)), 1.0, 1e-13);
  // (No ordering of sigma_zz against sigma_xx, sigma_yy is asserted: near jamming G << K, so a
  // uniaxial strain raises all three nearly alike, and a 256-grain packing at fixed box starts
  // with a +-5 % anisotropic stress; measured, seeds 11-15, the order at sigma_zz = 2 p0 is
  // either way. The response to a small strain is checked against the stiffness matrix below.)
  std::printf("  sigma_xx / sigma_zz = %.4f, sigma_yy / sigma_zz = %.4f\n", s.stress(0, 0) / s.stress(2, 2),
              s.stress(1, 1) / s.stress(2, 2));
  ASSERT_EQ(st.contacts.size(), s.contacts);
  EXPECT_NEAR(SigmaZzFromContacts(st) / s.stress(2, 2), 1.0, 1e-12);
}

// Two paths to the same response: a small quasi-static uniaxial step (sigma_zz up by 0.1 %,
// strain eps ~ 6e-7) changes each normal stress by C_i,zz eps with C the RELAXED stiffness of
// the stiffness-matrix path (moduli.h, non-affine relaxation by CHOLMOD). Measured: agreement
// to 2e-4 (2e-3 for a 1 % step: the remainder is the nonlinearity, O(eps)); the affine C is
// off by 35 % (lateral) to 2.2x (axial), so the test tells the relaxed response from it.
TEST(Uniaxial, SmallStepMatchesTheRelaxedStiffness) {
  State st = RandomJammed(256, 11);
  ModuliOptions mo;
  const ModuliSummary m = ComputeModuli(mo, st.packing);
  const Mat3 s0 = m.stress;
  CompressUniaxialOptions o;
  o.target_sigma_zz = 1.001 * s0(2, 2);
  o.relative_tolerance = 1e-9;
  const CompressionSummary s = CompressUniaxial(o, st);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  const double eps = s.strain_zz;
  ASSERT_GT(eps, 0.0);
  for (int i = 0; i < 3; ++i) {
    const double measured = s.stress(i, i) - s0(i, i);
    const double relaxed = m.c_relaxed(i, 2) * eps, affine = m.c_affine(i, 2) * eps;
    std::printf("  d sigma_%c%c: measured %.6g Pa, relaxed C %.6g Pa (ratio %.6f), affine C %.6g Pa\n", "xyz"[i],
                "xyz"[i], measured, relaxed, relaxed / measured, affine);
    EXPECT_NEAR(relaxed / measured, 1.0, 1e-3);
    EXPECT_GT(std::abs(affine / measured - 1.0), 0.2) << "the affine response is not told apart";
  }
}

TEST(Uniaxial, ScaleZToTouchesOnlyZ) {
  Packing p = Fcc(2, 3e-4, kR);
  const Packing before = p;
  ScaleZTo(p, 0.9 * before.box.h()(2, 2));
  EXPECT_EQ(p.box.h()(2, 2), 0.9 * before.box.h()(2, 2));
  EXPECT_EQ(p.box.h()(0, 0), before.box.h()(0, 0));
  EXPECT_EQ(p.box.h()(1, 1), before.box.h()(1, 1));
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_EQ(p.position[i].x(), before.position[i].x());
    EXPECT_EQ(p.position[i].y(), before.position[i].y());
    EXPECT_NEAR(p.position[i].z(), 0.9 * before.position[i].z(), 1e-18);
  }
  EXPECT_THROW(ScaleZTo(p, 0.0), Error);
  EXPECT_THROW(ScaleZTo(p, std::numeric_limits<double>::quiet_NaN()), Error);
}

using testing_support::ExpectThrowWith;

void ExpectInvalid(const CompressUniaxialOptions& o, const std::string& needle) {
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find(needle), std::string::npos) << why;
  EXPECT_EQ(why.rfind("compress uniaxial: ", 0), 0u) << why;
}

TEST(Uniaxial, InvalidOptionsAndInputsRejected) {
  CompressUniaxialOptions o;
  ExpectInvalid(o, "target sigma_zz must be finite and > 0 Pa (got 0)");  // the default: required
  o.target_sigma_zz = -1e5;
  ExpectInvalid(o, "target sigma_zz must be finite and > 0 Pa (got -100000)");
  o.target_sigma_zz = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(o, "target sigma_zz");
  o.target_sigma_zz = std::numeric_limits<double>::infinity();
  ExpectInvalid(o, "target sigma_zz");
  o.target_sigma_zz = 1e5;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.relative_tolerance = 0.0;
  ExpectInvalid(o, "relative tolerance must be in (0, 1)");
  o.relative_tolerance = 1e-6;
  o.max_strain_step = 0.0;
  ExpectInvalid(o, "max strain step must be in (0, 0.5)");
  o.max_strain_step = 0.5;
  ExpectInvalid(o, "max strain step");
  o.max_strain_step = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(o, "max strain step");
  o.max_strain_step = 1e-3;
  o.max_minimizations = 0;
  ExpectInvalid(o, "max minimizations must be > 0");
  o.max_minimizations = 100;
  o.law.material.poisson = 0.6;
  ExpectInvalid(o, "Poisson ratio");
  o.law = ContactLaw{};
  o.minimizer.force_tolerance = -1.0;
  ExpectInvalid(o, "force tolerance");
  o.minimizer = ProtocolMinimizerDefaults();
  ASSERT_TRUE(o.IsValid(&why)) << why;

  // Invalid options throw the same message from CompressUniaxial, before touching the state.
  State base;
  base.packing = Fcc(3, 2.0 * std::sqrt(2.0) * kR * 1.01, kR);  // no contact
  const Packing untouched = base.packing;
  CompressUniaxialOptions bad = o;
  bad.target_sigma_zz = -5.0;
  ExpectThrowWith([&] { CompressUniaxial(bad, base); }, "compress uniaxial: target sigma_zz must be finite");
  EXPECT_EQ(base.packing.box.h(), untouched.box.h());
  EXPECT_EQ(base.packing.position, untouched.position);

  // Hertz overlap beyond 0.1 on input.
  State over;
  over.packing = Fcc(3, std::sqrt(2.0) * (2.0 - 0.15) * kR, kR);
  ExpectThrowWith([&] { CompressUniaxial(o, over); }, "compress uniaxial: input overlap delta/R = 0.15");
  // Non-orthorhombic box.
  State tri = base;
  Mat3 h = tri.packing.box.h();
  h(0, 1) = 0.1 * h(0, 0);
  tri.packing.box = Box::FromMatrix(h);
  ExpectThrowWith([&] { CompressUniaxial(o, tri); }, "only orthorhombic boxes");
  // Invalid state.
  State broken = base;
  broken.packing.radius.pop_back();
  ExpectThrowWith([&] { CompressUniaxial(o, broken); }, "compress uniaxial:");

  // A target beyond phi = 0.9: FCC at delta/R = 0.05 (phi = 0.80) to 1e12 Pa needs more than
  // the eps_zz = 1 - 0.80/0.9 = 0.11 allowed: kFailure, the last state returned.
  State dense;
  dense.packing = Fcc(3, std::sqrt(2.0) * (2.0 - 0.05) * kR, kR);
  CompressUniaxialOptions far = o;
  far.target_sigma_zz = 1e12;
  far.max_strain_step = 0.02;
  const CompressionSummary s = CompressUniaxial(far, dense);
  Print(s);
  EXPECT_EQ(s.termination, Termination::kFailure);
  EXPECT_NE(s.message.find("not reached for phi in [0.05, 0.9]"), std::string::npos) << s.message;
  EXPECT_LE(s.phi, kMaxProtocolPhi);
  EXPECT_GT(s.strain_zz, 0.0);
}

}  // namespace
}  // namespace jampack
