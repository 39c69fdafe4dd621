// g(r) and S(k) oracles: the ideal gas (g = 1, S = 1), normalisation against a brute-force
// neighbour count, the FCC crystal (g only at the lattice distances with the coordination numbers
// 12, 6, 24, 12; S = N at the Bragg vectors and 0 elsewhere; the FFT route's Bragg amplitude
// predicted exactly from the window and its aliases), two particles (S(k) = 1 + cos(k.u) exactly),
// and the FFT route against the direct sum on a random sequential addition packing.
#include "jampack/analysis/structure.h"

#include "jampack/analysis/fit.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "support/expect_error.h"
#include "support/lattice.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <complex>
#include <map>
#include <string>
#include <vector>

namespace jampack {
namespace {

// n uniform random points in an orthorhombic box, every radius R.
Packing IdealGas(std::size_t n, const Vec3& L, double R, std::uint64_t seed) {
  Packing p;
  p.box = Box::Orthorhombic(L[0], L[1], L[2]);
  Rng rng(seed);
  for (std::size_t i = 0; i < n; ++i) {
    p.position.emplace_back(rng.Uniform(0, L[0]), rng.Uniform(0, L[1]), rng.Uniform(0, L[2]));
    p.radius.push_back(R);
  }
  return p;
}

// Random sequential addition of n equal spheres (radius R = 1 mm) to phi = 0.3.
Packing Rsa(std::size_t n, std::uint64_t seed) {
  return MakeRandomGas(std::vector<double>(n, 1e-3), 0.3, seed).packing;
}

using testing_support::ExpectThrowWith;

// ---------------------------------------------------------------------------------------------
// g(r)

TEST(RadialDistribution, IdealGasIsOne) {
  // N = 20000 in a unit box, d = 0.09, bins of 0.2 d: >= 9e4 pairs per bin from r = 0.5 d, so
  // the Poisson scatter is <= 0.33 % and 0.02 is > 6 standard deviations.
  const double d = 0.09;
  const Packing p = IdealGas(20000, Vec3(1, 1, 1), d / 2, 11);
  RadialDistributionOptions o;
  o.bin_width = 0.2;
  o.r_max = 2.6;
  const RadialDistribution g = ComputeRadialDistribution(p, o);
  EXPECT_NEAR(g.mean_diameter, d, 1e-12 * d);
  EXPECT_DOUBLE_EQ(g.number_density, 20000.0);
  EXPECT_NEAR(g.bin_width, 0.2 * d, 1e-12 * d);
  ASSERT_EQ(g.r.size(), 13u);
  int checked = 0;
  for (std::size_t b = 0; b < g.r.size(); ++b) {
    if (g.r[b] < 0.5 * d * (1 - 1e-9) || g.r[b] > 2.5 * d * (1 + 1e-9)) continue;
    EXPECT_NEAR(g.g[b], 1.0, 0.02) << "r = " << g.r[b] / d << " d";
    ++checked;
  }
  EXPECT_EQ(checked, 11);
}

TEST(RadialDistribution, IntegralEqualsBruteForceNeighbourCount) {
  // sum_b rho g_b V_b up to an edge r = mean number of neighbours closer than r, counted O(N^2).
  const Packing p = Rsa(500, 3);
  RadialDistributionOptions o;
  o.bin_width = 0.05;
  o.r_max = 3.0;
  const RadialDistribution g = ComputeRadialDistribution(p, o);
  ASSERT_EQ(g.r.size(), 60u);
  const std::size_t n = p.size();
  for (std::size_t edge_bin : {20u, 21u, 33u, 47u, 59u}) {
    const double r = (edge_bin + 1) * g.bin_width;
    double brute = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j)
        if (i != j && p.box.MinimumImage(p.position[j] - p.position[i]).norm() < r) brute += 1;
    brute /= n;
    double integral = 0;
    for (std::size_t b = 0; b <= edge_bin; ++b) {
      const double lo = b * g.bin_width, hi = (b + 1) * g.bin_width;
      integral += g.number_density * g.g[b] * 4.0 * M_PI / 3.0 * (hi * hi * hi - lo * lo * lo);
    }
    ASSERT_GT(brute, 0.5);
    EXPECT_NEAR(integral / brute, 1.0, 1e-12) << "r = " << r / g.mean_diameter << " d";
    EXPECT_NEAR(g.cumulative[edge_bin] / brute, 1.0, 1e-12);
  }
  // No overlaps in RSA: nothing below contact.
  EXPECT_EQ(g.cumulative[19], 0.0);  // r < d
  EXPECT_TRUE(g.contact.found);
  EXPECT_GE(g.contact.r, g.mean_diameter);
}

TEST(RadialDistribution, FccOnlyAtLatticeDistances) {
  // Touching FCC: d = a / sqrt 2. Shells a/sqrt2 = d (12), a = sqrt2 d (6), a sqrt(3/2) = sqrt3 d
  // (24), sqrt2 a = 2 d (12). Bin 0.003 d keeps every distance away from a bin edge.
  const double a = 1.5e-3, R = a / (2 * std::sqrt(2.0));
  const Packing p = testing_support::Fcc(4, a, R);
  RadialDistributionOptions o;
  o.bin_width = 0.003;
  o.r_max = 2.05;
  const RadialDistribution g = ComputeRadialDistribution(p, o);
  const double d = g.mean_diameter;
  EXPECT_NEAR(d, a / std::sqrt(2.0), 1e-15);
  const double dist[4] = {d, std::sqrt(2.0) * d, std::sqrt(3.0) * d, 2.0 * d};
  const double coord[4] = {12, 6, 24, 12};
  std::vector<std::size_t> nonzero;
  for (std::size_t b = 0; b < g.g.size(); ++b)
    if (g.g[b] != 0.0) nonzero.push_back(b);
  ASSERT_EQ(nonzero.size(), 4u);
  double cum = 0;
  for (int s = 0; s < 4; ++s) {
    const std::size_t b = nonzero[s];
    EXPECT_LE(std::abs(g.r[b] - dist[s]), 0.5 * g.bin_width) << "shell " << s;
    const double lo = b * g.bin_width, hi = lo + g.bin_width;
    const double shell = 4.0 * M_PI / 3.0 * (hi * hi * hi - lo * lo * lo);
    EXPECT_NEAR(g.g[b], coord[s] / (g.number_density * shell), 1e-9 * g.g[b]);
    cum += coord[s];
    EXPECT_DOUBLE_EQ(g.cumulative[b], cum);
  }
  // Contact peak at d, split second peak at sqrt3 d and 2 d.
  ASSERT_TRUE(g.contact.found && g.second_sqrt3.found && g.second_two.found);
  EXPECT_EQ(g.contact.r, g.r[nonzero[0]]);
  EXPECT_EQ(g.second_sqrt3.r, g.r[nonzero[2]]);
  EXPECT_EQ(g.second_two.r, g.r[nonzero[3]]);
  EXPECT_EQ(g.second_sqrt3.g, g.g[nonzero[2]]);
}

TEST(RadialDistribution, PeaksNotFoundBeyondRange) {
  const Packing p = Rsa(300, 5);
  RadialDistributionOptions o;
  o.bin_width = 0.05;
  o.r_max = 1.5;
  const RadialDistribution g = ComputeRadialDistribution(p, o);
  EXPECT_TRUE(g.contact.found);
  EXPECT_FALSE(g.second_sqrt3.found);
  EXPECT_FALSE(g.second_two.found);
}

// ---------------------------------------------------------------------------------------------
// S(k), direct route

TEST(StructureFactor, IdealGasIsOne) {
  // S of one vector is exponentially distributed (mean 1, std 1) and k, -k are one sample: shells
  // with >= 10^4 vectors scatter by <= 1.4 %, so 0.05 is > 3.5 standard deviations.
  const Packing p = IdealGas(2000, Vec3(1, 1, 1), 0.01, 21);
  StructureFactorOptions o;
  o.k_max = 30;
  o.bin_width = 5;
  o.fft = false;
  const StructureFactor s = ComputeStructureFactor(p, o);
  EXPECT_TRUE(s.fft.k.empty());
  int checked = 0;
  for (std::size_t b = 0; b < s.direct.k.size(); ++b) {
    if (s.direct.count[b] < 10000) continue;
    EXPECT_NEAR(s.direct.s[b], 1.0, 0.05) << "k = " << s.direct.k[b];
    ++checked;
  }
  EXPECT_GE(checked, 3);
}

// Analytic S for two particles at separation u: S(k) = |1 + exp(-i k.u)|^2 / 2 = 1 + cos(k.u).
TEST(StructureFactor, TwoParticlesExactShellsAndSmallK) {
  const Vec3 L(2.0, 1.0, 1.5);
  Packing p;
  p.box = Box::Orthorhombic(L[0], L[1], L[2]);
  const Vec3 u(L[0] / 3, 0.1, 0.2);
  p.position = {Vec3(0.3, 0.4, 0.5), Vec3(0.3, 0.4, 0.5) + u};
  p.radius = {0.01, 0.01};
  StructureFactorOptions o;
  o.k_max = 6;  // units of 2 pi / L_min = 2 pi / 1
  o.bin_width = 1;
  o.fft = false;
  const StructureFactor s = ComputeStructureFactor(p, o);

  // Brute enumeration of every vector with 0 < |k| <= k_max, binned like the library.
  const double unit = 2 * M_PI / 1.0, dk = unit, k_max = 6 * unit;
  std::map<long, std::array<double, 3>> shells;  // b -> sum k, sum S, count
  for (int nx = -20; nx <= 20; ++nx)
    for (int ny = -20; ny <= 20; ++ny)
      for (int nz = -20; nz <= 20; ++nz) {
        const Vec3 k(2 * M_PI * nx / L[0], 2 * M_PI * ny / L[1], 2 * M_PI * nz / L[2]);
        const double kn = k.norm();
        if (kn == 0 || kn > k_max * (1 + 1e-12)) continue;
        auto& acc = shells[static_cast<long>(std::floor(kn / dk + 0.5))];
        acc[0] += kn;
        acc[1] += 1 + std::cos(k.dot(u));
        acc[2] += 1;
      }
  ASSERT_EQ(s.direct.k.size(), shells.size());
  std::size_t i = 0;
  std::vector<double> fk, fs;
  for (const auto& [b, acc] : shells) {
    EXPECT_EQ(s.direct.count[i], static_cast<std::size_t>(acc[2])) << "shell " << b;
    EXPECT_NEAR(s.direct.k[i], acc[0] / acc[2], 1e-12 * s.direct.k[i]);
    EXPECT_NEAR(s.direct.s[i], acc[1] / acc[2], 1e-12);
    if (i < 5) {
      fk.push_back(acc[0] / acc[2]);
      fs.push_back(acc[1] / acc[2]);
    }
    ++i;
  }
  // Smallest |k| = 2 pi / L_x, only (+-1, 0, 0): S = 1 + cos(2 pi / 3) = 1/2.
  EXPECT_NEAR(s.k_min, 2 * M_PI / L[0], 1e-12);
  EXPECT_NEAR(s.s_kmin, 0.5, 1e-12);
  const LinearFit line = FitLine(fk, fs);
  EXPECT_NEAR(s.slope, line.slope, 1e-12 * std::abs(line.slope) + 1e-15);
  EXPECT_NEAR(s.intercept, line.intercept, 1e-12);
}

// FCC, 4 cells of a = 1 m: in units of 2 pi / L = 2 pi / (4 a) the Bragg vectors are 4 (h, k, l)
// with h, k, l all even or all odd. Below |n| = 9 these are (111), |n|^2 = 48 (only
// (+-4, +-4, +-4) have that norm) and (200), |n|^2 = 64 (only the six (+-8, 0, 0)). Shell width
// 0.01 leaves one |n|^2 per shell.
constexpr int kCells = 4;
constexpr double kA = 1.0;

Packing OffGridFcc() {
  // Offset 0.2137 a puts no site on a grid node of the FFT test grids.
  return testing_support::Fcc(kCells, kA, kA / (2 * std::sqrt(2.0)), 0.2137);
}

TEST(StructureFactor, FccBraggPeaksDirect) {
  const Packing p = OffGridFcc();
  const double n = p.size();
  StructureFactorOptions o;
  o.k_max = 9;
  o.bin_width = 0.01;
  o.fft = false;
  const StructureFactor s = ComputeStructureFactor(p, o);
  const double unit = 2 * M_PI / (kCells * kA);
  int bragg = 0;
  for (std::size_t b = 0; b < s.direct.k.size(); ++b) {
    const long m = std::lround(std::pow(s.direct.k[b] / unit, 2));
    if (m == 48 || m == 64) {
      EXPECT_NEAR(s.direct.s[b] / n, 1.0, 1e-12) << "|n|^2 = " << m;
      EXPECT_EQ(s.direct.count[b], m == 48 ? 8u : 6u);
      ++bragg;
    } else {
      EXPECT_LT(s.direct.s[b], 1e-20 * n) << "|n|^2 = " << m;
    }
  }
  EXPECT_EQ(bragg, 2);
  EXPECT_LT(s.s_kmin, 1e-20);  // a crystal is hyperuniform
}

// The FFT route at a Bragg vector, predicted from the window: rho_grid(k) sums
// W(k + 2 pi M m / L) rho(k + 2 pi M m / L) over integer m. With M = 64 the aliases
// k + 2 pi (16 m) / a are Bragg vectors of the same parity class, rho = N exp(-i q . o) there
// (o = 0.2137 a (1, 1, 1) the lattice offset), so
//   S_fft / N = |sum_m W(k + k_m) exp(-2 pi i 16 (m_x + m_y + m_z) 0.2137)|^2 / W(k)^2.
// The window division undoes W(k)^2 (7 % at (111) for CIC, 11 % for TSC), the aliases leave a
// few per cent, which the prediction includes; its truncation at |m_a| <= 2000 is < 1e-5.
double PredictedBragg(const std::array<int, 3>& nvec, int M, double power) {
  auto w1 = [&](double x) { return x == 0 ? 1.0 : std::pow(std::sin(M_PI * x) / (M_PI * x), power); };
  // The sum over m factorises into one sum per axis.
  std::complex<double> product = 1;
  double w0 = 1;
  for (int a = 0; a < 3; ++a) {
    const double x = nvec[a] / double(M);
    std::complex<double> sum = 0;
    for (int m = -2000; m <= 2000; ++m) sum += w1(x + m) * std::polar(1.0, -2 * M_PI * (M / kCells) * m * 0.2137);
    product *= sum;
    w0 *= w1(x);
  }
  return std::norm(product) / (w0 * w0);
}

// Bound on any aliasing: |S_fft / N - 1| <= (1 + B)^2 - 1, B = sum_{m != 0} |W(k + k_m)| / W(k).
double AliasBound(const std::array<int, 3>& nvec, int M, double power) {
  auto w1 = [&](double x) { return x == 0 ? 1.0 : std::pow(std::sin(M_PI * x) / (M_PI * x), power); };
  double all = 1, w0 = 1;
  for (int a = 0; a < 3; ++a) {
    const double x = nvec[a] / double(M);
    double sum = 0;
    for (int m = -2000; m <= 2000; ++m) sum += std::abs(w1(x + m));
    all *= sum;
    w0 *= w1(x);
  }
  return all / w0 - 1;
}

TEST(StructureFactor, FccBraggPeaksFftMatchWindowPrediction) {
  const Packing p = OffGridFcc();
  const double n = p.size();
  for (MassAssignment window : {MassAssignment::kCic, MassAssignment::kTsc}) {
    StructureFactorOptions o;
    o.k_max = 9;
    o.bin_width = 0.01;
    o.grid = 64;
    o.window = window;
    const StructureFactor s = ComputeStructureFactor(p, o);
    EXPECT_EQ(s.window, MassAssignmentName(window));
    const double power = window == MassAssignment::kCic ? 2 : 3;
    const double unit = 2 * M_PI / (kCells * kA);
    int bragg = 0;
    for (std::size_t b = 0; b < s.fft.k.size(); ++b) {
      const long m = std::lround(std::pow(s.fft.k[b] / unit, 2));
      // Every vector 4 (h, k, l) has |n|^2 divisible by 16: other shells hold no Bragg vector.
      if (m % 16 != 0) EXPECT_LT(s.fft.s[b], 1e-12 * n) << "|n|^2 = " << m;
      if (m == 48 || m == 64) {
        std::vector<std::array<int, 3>> vecs;
        if (m == 48) {
          for (int sx : {-4, 4})
            for (int sy : {-4, 4})
              for (int sz : {-4, 4}) vecs.push_back({sx, sy, sz});
        } else {
          for (int sgn : {-8, 8}) {
            vecs.push_back({sgn, 0, 0});
            vecs.push_back({0, sgn, 0});
            vecs.push_back({0, 0, sgn});
          }
        }
        double predicted = 0, bound = 0;
        for (const auto& v : vecs) {
          predicted += PredictedBragg(v, 64, power);
          bound = std::max(bound, AliasBound(v, 64, power));
        }
        predicted /= vecs.size();
        EXPECT_NEAR(s.fft.s[b] / n, predicted, 1e-5) << MassAssignmentName(window) << " |n|^2 = " << m;
        // Whatever the phases, aliasing keeps the deconvolved peak within (1 + B)^2 - 1 of N (CIC
        // (200): B = 0.053, the peak is 0.951 N; without the division by W^2 it would be 0.86 N).
        EXPECT_LT(bound, 0.06);
        EXPECT_NEAR(s.fft.s[b] / n, 1.0, (1 + bound) * (1 + bound) - 1) << MassAssignmentName(window) << " |n|^2 = " << m;
        ++bragg;
      }
    }
    EXPECT_EQ(bragg, 2);
  }
}

// ---------------------------------------------------------------------------------------------
// FFT route against the direct sum

TEST(StructureFactor, FftAgreesWithDirectBelowHalfNyquist) {
  // RSA to phi = 0.3 (structured: S(k_min) ~ 0.05, a peak near k d ~ 7). M = 128: half the grid
  // Nyquist is 32 (2 pi / L); both routes see the same vectors in every complete shell, so the
  // difference is the assignment's aliasing alone, <= 1.5 % at half Nyquist for CIC.
  const Packing p = Rsa(2000, 7);
  StructureFactorOptions o;
  o.k_max = 32;
  o.grid = 128;
  for (MassAssignment window : {MassAssignment::kCic, MassAssignment::kTsc}) {
    o.window = window;
    const StructureFactor s = ComputeStructureFactor(p, o);
    const double half_ny = 0.5 * s.fft_nyquist;
    EXPECT_NEAR(half_ny, 32 * 2 * M_PI / p.box.Lengths()[0], 1e-9 * half_ny);
    std::size_t compared = 0;
    double worst = 0;
    for (std::size_t b = 0; b < s.direct.k.size() && b < s.fft.k.size(); ++b) {
      ASSERT_NEAR(s.direct.k[b], s.fft.k[b], 1e-12 * s.direct.k[b]);
      ASSERT_EQ(s.direct.count[b], s.fft.count[b]);
      if (s.direct.k[b] + s.bin_width > half_ny) break;  // shells wholly below half Nyquist
      const double rel = s.fft.s[b] / s.direct.s[b] - 1;
      worst = std::max(worst, std::abs(rel));
      EXPECT_NEAR(rel, 0.0, 0.02) << MassAssignmentName(window) << " k = " << s.direct.k[b];
      ++compared;
    }
    EXPECT_GE(compared, 30u);
    if (window == MassAssignment::kTsc) EXPECT_LT(worst, 0.005);
    EXPECT_LT(s.s_kmin, 0.3);  // RSA at phi 0.3 is far below the ideal gas at small k
    EXPECT_GE(s.fft_seconds, 0.0);
  }
}

TEST(StructureFactor, FftAgreesWithDirectInOrthorhombicBox) {
  // The same RSA packing stretched to Lx : Ly : Lz = 1.3 : 1 : 0.8 (a different grid spacing per
  // axis). Half the Nyquist pi M / (2 L_max) is 32 * 0.8 / 1.3 = 19.7 (2 pi / L_min).
  Packing p = Rsa(2000, 8);
  const double L = p.box.Lengths()[0];
  p.box = Box::Orthorhombic(1.3 * L, L, 0.8 * L);
  for (Vec3& x : p.position) x = Vec3(1.3 * x[0], x[1], 0.8 * x[2]);
  StructureFactorOptions o;
  o.k_max = 20;
  o.grid = 128;
  const StructureFactor s = ComputeStructureFactor(p, o);
  EXPECT_NEAR(s.k_min, 2 * M_PI / (1.3 * L), 1e-12 * s.k_min);
  std::size_t compared = 0;
  for (std::size_t b = 0; b < s.direct.k.size() && b < s.fft.k.size(); ++b) {
    if (s.direct.k[b] + s.bin_width > 0.5 * s.fft_nyquist) break;
    ASSERT_EQ(s.direct.count[b], s.fft.count[b]);
    EXPECT_NEAR(s.fft.s[b] / s.direct.s[b], 1.0, 0.02) << "k = " << s.direct.k[b];
    ++compared;
  }
  EXPECT_GE(compared, 15u);
}

TEST(StructureFactor, Reproducible) {
  const Packing p = Rsa(400, 9);
  StructureFactorOptions o;
  o.grid = 32;
  const StructureFactor a = ComputeStructureFactor(p, o), b = ComputeStructureFactor(p, o);
  EXPECT_EQ(a.direct.s, b.direct.s);
  EXPECT_EQ(a.fft.s, b.fft.s);
  EXPECT_EQ(a.slope, b.slope);
  const RadialDistribution g1 = ComputeRadialDistribution(p), g2 = ComputeRadialDistribution(p);
  EXPECT_EQ(g1.g, g2.g);
}

// ---------------------------------------------------------------------------------------------
// Bad input

TEST(Structure, BadInputThrows) {
  const Packing good = Rsa(300, 1);
  Packing empty;
  ExpectThrowWith([&] { ComputeRadialDistribution(empty); }, "N = 0");
  ExpectThrowWith([&] { ComputeStructureFactor(empty); }, "N = 0");
  Packing bad = good;
  bad.radius[7] = std::nan("");
  ExpectThrowWith([&] { ComputeRadialDistribution(bad); }, "particle 7");
  ExpectThrowWith([&] { ComputeStructureFactor(bad); }, "particle 7");
  Packing tri = good;
  Mat3 h = tri.box.h();
  h(0, 1) = 0.1 * h(0, 0);
  tri.box = Box::FromMatrix(h);
  ExpectThrowWith([&] { ComputeRadialDistribution(tri); }, "orthorhombic");
  ExpectThrowWith([&] { ComputeStructureFactor(tri); }, "orthorhombic");

  auto gr = [&](double bin, double rmax) {
    RadialDistributionOptions o;
    o.bin_width = bin;
    o.r_max = rmax;
    return ComputeRadialDistribution(good, o);
  };
  ExpectThrowWith([&] { gr(0, 3); }, "bin width");
  ExpectThrowWith([&] { gr(std::nan(""), 3); }, "bin width");
  ExpectThrowWith([&] { gr(0.01, -1); }, "r_max");
  ExpectThrowWith([&] { gr(0.01, INFINITY); }, "r_max");
  ExpectThrowWith([&] { gr(1e-9, 3); }, "exceeds the limit");
  ExpectThrowWith([&] { gr(0.01, 100); }, "half the shortest box length");

  auto sk = [&](auto edit) {
    StructureFactorOptions o;
    o.grid = 16;
    edit(o);
    return ComputeStructureFactor(good, o);
  };
  ExpectThrowWith([&] { sk([](StructureFactorOptions& o) { o.grid = 7; }); }, "FFT grid");
  ExpectThrowWith([&] { sk([](StructureFactorOptions& o) { o.grid = 6; }); }, "FFT grid");
  ExpectThrowWith([&] { sk([](StructureFactorOptions& o) { o.grid = 33; }); }, "FFT grid");
  ExpectThrowWith([&] { sk([](StructureFactorOptions& o) { o.k_max = std::nan(""); }); }, "k_max");
  ExpectThrowWith([&] { sk([](StructureFactorOptions& o) { o.k_max = 0.5; }); }, "k_max");
  ExpectThrowWith([&] { sk([](StructureFactorOptions& o) { o.k_max = 1e6; }); }, "wave vectors");
  ExpectThrowWith([&] { sk([](StructureFactorOptions& o) { o.bin_width = 0; }); }, "shell width");
  ExpectThrowWith([&] { sk([](StructureFactorOptions& o) { o.fit_shells = 1; }); }, "at least 2 shells");
  ExpectThrowWith([&] { sk([](StructureFactorOptions& o) { o.k_max = 2; }); }, "raise k_max");
  ExpectThrowWith([&] { sk([](StructureFactorOptions& o) { o.window = static_cast<MassAssignment>(5); }); },
                   "window");
  // The defaults are valid.
  std::string why;
  EXPECT_TRUE(RadialDistributionOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(StructureFactorOptions{}.IsValid(&why)) << why;
}

}  // namespace
}  // namespace jampack
