// Elastic moduli of frictionless Hertz packings against the jamming scaling laws (label
// `validate`; measured 70 s wall on the loaded 2-core development machine, 5 packings).
// Measured (2026-12-18, our L-BFGS, enthalpy route to each pressure): a = 0.349 +- 0.004,
// b = 0.666 +- 0.048 (10 kPa - 10 MPa), median G/G_aff = 0.0062 at 1 kPa and 0.128 at 10 MPa,
// <K/K_aff> = 0.83-0.86, (G/K)/(Z'-6) = 0.168 ... 0.101 (spread 1.66). Single packings can
// have G < 0 (see below): N = 1000 is small near jamming.
//
// Ensemble: 5 packings of N = 1000 equal glass spheres (R = 0.1 mm), each grown by
// Lubachevsky-Stillinger to phi = 0.63 (unjammed), then taken up a pressure ladder
// p = 1 kPa ... 10 MPa (p/E* = 2.8e-8 ... 2.8e-4), each step CompressToPressure from the previous
// minimised state (RunSweep). At every step: ComputeModuli (CHOLMOD). Checks (physics.md
// sections 2 and 3):
//   - K <= K_aff and G <= G_aff on every packing;
//   - G/G_aff -> 0 as p -> 0 (below 0.1 at 1 kPa, and increasing with p), while K/K_aff stays of
//     order one (> 0.5 everywhere);
//   - K ~ p^a (ensemble mean) with a = 1/3 +- 0.05 (least squares in log-log over the ladder),
//     G ~ p^b (ensemble median) with b = 2/3 +- 0.07 over the ladder points in the scaling
//     regime (below);
//   - G/K ~ (Z - 6): the ratio (median G/K)/(Z' - 6) varies by less than a factor 2 over those.
// Medians for G: one packing of N = 1000 in a few can be unstable to some shear at fixed box
// shape even well inside the scaling regime (measured: seed 2 of this ensemble at 1e5 Pa,
// N'(Z'-6) = 150, G = -1.0e6 Pa with the enthalpy route to the pressure, while the other two
// have G = 3.1-3.5e6 Pa); a mean over 3 then mixes a saddle into the solid's modulus. Shear-
// stabilised states (box shape relaxed) would remove them; this version has fixed box shapes.
// Scaling regime: the jamming scalings of G hold for N' (Z' - 6) >> 1 (Goodrich, Liu & Nagel,
// PRL 109, 095704 (2012)); with only a few excess contacts a periodic packing at fixed box shape
// may even be unstable to some shear (G < 0; Dagois-Bohy et al., PRL 109, 095703 (2012)). The
// G checks use the points whose ensemble mean N' (Z' - 6) is at least 50: here p >= 10 kPa
// (N' (Z' - 6) ~ 20 at 1 kPa, ~ 65 at 10 kPa). Every point still checks K <= K_aff, G <= G_aff.
#include "jampack/stiffness/moduli.h"

#include "jampack/analysis/fit.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/soft/sweep.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

namespace jampack {
namespace {

constexpr double kR = 1e-4;  // [m]

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void Record(const std::string& key, double value) {
  ::testing::Test::RecordProperty(key, std::to_string(value));
  std::printf("  %-34s %.10g\n", key.c_str(), value);
}

TEST(ModuliValidation, HertzScalingWithPressure) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<double> pressures = LogSpaced(1e3, 1e7, 5);
  const int kSeeds = 5;
  std::vector<std::vector<ModuliSummary>> all(pressures.size());
  for (int seed = 0; seed < kSeeds; ++seed) {
    State st = MakeRandomGas(std::vector<double>(1000, kR), 0.3, 41 + seed);
    HardSphereOptions hs;
    hs.growth_rate = 1e-2;
    hs.target_phi = 0.63;
    hs.jam_pressure = 0.0;
    hs.seed = 41 + seed;
    const HardSphereSummary h = RunHardSphere(hs, st);
    ASSERT_EQ(h.termination, Termination::kConverged) << h.message;
    SweepOptions so;
    so.target_pressures = pressures;
    so.relative_tolerance = 1e-3;
    so.max_step = 3e-3;
    std::size_t step = 0;
    const SweepSummary sw = RunSweep(so, st, [&](const State& s, const CompressionSummary& cs) {
      ModuliOptions mo;
      mo.law = so.law;
      const ModuliSummary m = ComputeModuli(mo, s.packing);
      std::printf("  seed %d  p %.3g Pa  phi %.6f  Z' %.4f  K %.5g (K/K_aff %.3f)  G %.5g (G/G_aff %.4f)  "
                  "G/K %.4f  residual %.1e  %s\n",
                  seed, cs.pressure, cs.phi, m.z_nonrattler, m.bulk, m.bulk / m.bulk_affine, m.shear,
                  m.shear / m.shear_affine, m.g_over_k, m.residual, m.rigid ? "rigid" : "not rigid");
      all[step++].push_back(m);
    });
    ASSERT_EQ(sw.termination, Termination::kConverged) << sw.message;
    ASSERT_EQ(step, pressures.size());
  }

  std::vector<double> lp, lk, lpg, lg, ratio;
  std::printf("  %-10s %-12s %-12s %-10s %-10s %-8s %-10s %-8s\n", "p [Pa]", "<K> [Pa]", "med G [Pa]", "<K/Kaff>",
              "med G/Gaff", "<Z'>", "(G/K)/(Z'-6)", "N'(Z'-6)");
  std::vector<double> g_over_gaff;
  for (std::size_t k = 0; k < pressures.size(); ++k) {
    double K = 0, kk = 0, z = 0, p = 0, nexcess = 0;
    std::vector<double> Gs, ggs, gks;
    for (const ModuliSummary& m : all[k]) {
      nexcess += static_cast<double>(m.n_nonrattlers) * (m.z_nonrattler - 6.0);
      EXPECT_LE(m.bulk, m.bulk_affine * (1.0 + 1e-9));
      EXPECT_LE(m.shear, m.shear_affine * (1.0 + 1e-9));
      EXPECT_GT(m.bulk / m.bulk_affine, 0.5) << "K/K_aff not of order one at p = " << m.pressure;
      K += m.bulk;
      Gs.push_back(m.shear);
      kk += m.bulk / m.bulk_affine;
      ggs.push_back(m.shear / m.shear_affine);
      z += m.z_nonrattler;
      p += m.pressure;
      gks.push_back(m.g_over_k);
    }
    const double c = static_cast<double>(all[k].size());
    K /= c, kk /= c, z /= c, p /= c, nexcess /= c;
    const double G = Median(Gs), gg = Median(ggs), gk = Median(gks);
    lp.push_back(std::log(p));
    lk.push_back(std::log(K));
    g_over_gaff.push_back(gg);
    const bool scaling = nexcess >= 50.0;
    if (scaling) {
      lpg.push_back(std::log(p));
      lg.push_back(std::log(G));
      ratio.push_back(gk / (z - 6.0));
    }
    std::printf("  %-10.3g %-12.5g %-12.5g %-10.4f %-10.4f %-8.4f %-10.4g %-8.1f %s\n", p, K, G, kk, gg, z,
                gk / (z - 6.0), nexcess, scaling ? "" : "(below the scaling regime: not in the G checks)");
  }
  Record("shear_fit_points", double(lg.size()));
  ASSERT_GE(lg.size(), 3u) << "fewer than 3 ladder points with N' (Z' - 6) >= 50";
  const LinearFit fk = FitLine(lp, lk), fg = FitLine(lpg, lg);
  Record("bulk_exponent_a", fk.slope);
  Record("bulk_exponent_error", fk.slope_error);
  Record("shear_exponent_b", fg.slope);
  Record("shear_exponent_error", fg.slope_error);
  Record("g_over_gaff_at_1kPa", g_over_gaff.front());
  Record("g_over_gaff_at_10MPa", g_over_gaff.back());
  EXPECT_NEAR(fk.slope, 1.0 / 3.0, 0.05);
  EXPECT_NEAR(fg.slope, 2.0 / 3.0, 0.07);
  EXPECT_LT(g_over_gaff.front(), 0.1);
  EXPECT_LT(g_over_gaff.front(), g_over_gaff.back());
  const double rmin = *std::min_element(ratio.begin(), ratio.end());
  const double rmax = *std::max_element(ratio.begin(), ratio.end());
  Record("gk_over_dz_spread", rmax / rmin);
  EXPECT_GT(rmin, 0.0);
  EXPECT_LT(rmax / rmin, 2.0) << "G/K is not proportional to Z - 6 within a factor 2";

  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Record("total_wall_seconds", wall);
}

}  // namespace
}  // namespace jampack
