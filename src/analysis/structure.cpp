#include "jampack/analysis/structure.h"

#include "fftw_plan.h"
#include "jampack/analysis/fit.h"
#include "jampack/core/cell_list.h"
#include "jampack/core/error.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

namespace jampack {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
constexpr double kMaxGrBins = 1e7;          // r_max / bin_width
constexpr double kMinShellWidth = 0.01;     // units of 2 pi / L_min
constexpr int kMaxGrid = 1024;              // 8 GiB of grid
constexpr double kMaxDirectVectors = 2e8;   // half-space vectors of the direct sum

bool FinitePositive(double v) { return std::isfinite(v) && v > 0.0; }

// Validity and orthorhombic box, shared by both analyses; `what` prefixes the message.
void CheckOrthorhombicPacking(const Packing& packing, const char* what) {
  std::string why;
  if (!packing.IsValid(&why)) throw Error(std::string(what) + ": " + why);
  if (!packing.box.IsOrthorhombic())
    throw Error(std::string(what) + ": only orthorhombic boxes are supported (this box is triclinic)");
}

// Fractional coordinates of every particle in [0, 1)^3.
std::vector<Vec3> FractionalPositions(const Packing& packing) {
  std::vector<Vec3> s(packing.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    s[i] = packing.box.ToFractional(packing.box.Wrap(packing.position[i]));
    for (int a = 0; a < 3; ++a)
      if (!(s[i][a] < 1.0)) s[i][a] = 0.0;  // x/L may round up to 1 for x just below L
  }
  return s;
}

// Maximum of g over bins with centres in [lo, hi] [m]; the first such bin on ties.
GrPeak FindPeak(const RadialDistribution& rdf, double lo, double hi) {
  GrPeak p;
  for (std::size_t b = 0; b < rdf.r.size(); ++b) {
    if (rdf.r[b] < lo || rdf.r[b] > hi) continue;
    if (!p.found || rdf.g[b] > p.g) {
      p.found = true;
      p.r = rdf.r[b];
      p.g = rdf.g[b];
    }
  }
  return p;
}

// Shell averages of S over wave vectors: shell b holds |k| in [(b - 1/2) dk, (b + 1/2) dk).
class ShellAccumulator {
 public:
  explicit ShellAccumulator(double dk) : dk_(dk) {}
  void Add(double k, double s, std::size_t weight) {
    const std::size_t b = static_cast<std::size_t>(std::floor(k / dk_ + 0.5));
    if (b >= count_.size()) {
      sum_k_.resize(b + 1, 0.0);
      sum_s_.resize(b + 1, 0.0);
      count_.resize(b + 1, 0);
    }
    sum_k_[b] += weight * k;
    sum_s_[b] += weight * s;
    count_[b] += weight;
  }
  StructureFactorShells Shells() const {
    StructureFactorShells out;
    for (std::size_t b = 0; b < count_.size(); ++b) {
      if (count_[b] == 0) continue;
      out.k.push_back(sum_k_[b] / count_[b]);
      out.s.push_back(sum_s_[b] / count_[b]);
      out.count.push_back(count_[b]);
    }
    return out;
  }

 private:
  double dk_;
  std::vector<double> sum_k_, sum_s_;
  std::vector<std::size_t> count_;
};

// Direct sum rho_k = sum_j exp(-i k.r_j) over the half space of reciprocal-lattice vectors with
// 0 < |k| <= k_max (first non-zero of n_x, n_y, n_z positive); -k carries the conjugate. The
// vectors are grouped in columns of consecutive n_z at fixed (n_x, n_y), so each particle costs
// one complex product per vector from tabulated exp(-2 pi i n s_a).
struct DirectSum {
  struct Column {
    int nx, ny, nz_lo, nz_hi;
    std::size_t offset;
  };
  std::vector<Column> columns;
  std::vector<double> k2;  // |k|^2 per vector [1/m^2]
  int nmax[3] = {0, 0, 0};
};

DirectSum DirectVectors(const Vec3& L, double k_max) {
  DirectSum d;
  const double limit = k_max * k_max * (1.0 + 1e-12);
  auto k2_of = [&](int nx, int ny, int nz) {
    const double kx = kTwoPi * nx / L[0], ky = kTwoPi * ny / L[1], kz = kTwoPi * nz / L[2];
    return kx * kx + ky * ky + kz * kz;
  };
  for (int a = 0; a < 3; ++a) d.nmax[a] = static_cast<int>(std::floor(k_max * L[a] / kTwoPi * (1.0 + 1e-12)));
  for (int nx = 0; nx <= d.nmax[0]; ++nx)
    for (int ny = -d.nmax[1]; ny <= d.nmax[1]; ++ny) {
      if (nx == 0 && ny < 0) continue;
      int hi = d.nmax[2];
      while (hi >= 0 && k2_of(nx, ny, hi) > limit) --hi;
      if (hi < 0) continue;
      const int lo = (nx == 0 && ny == 0) ? 1 : -hi;
      if (lo > hi) continue;
      d.columns.push_back({nx, ny, lo, hi, d.k2.size()});
      for (int nz = lo; nz <= hi; ++nz) d.k2.push_back(k2_of(nx, ny, nz));
    }
  return d;
}

// |rho_k|^2 / N for every vector of `d`.
std::vector<double> DirectStructureFactor(const std::vector<Vec3>& frac, const DirectSum& d) {
  const std::size_t nk = d.k2.size();
  std::vector<double> re(nk, 0.0), im(nk, 0.0);
  // Tables c_a[n + nmax_a] + i s_a[n + nmax_a] = exp(-2 pi i n s_a), n in [-nmax_a, nmax_a].
  std::vector<double> c[3], s[3];
  for (int a = 0; a < 3; ++a) {
    c[a].resize(2 * d.nmax[a] + 1);
    s[a].resize(2 * d.nmax[a] + 1);
  }
  for (const Vec3& f : frac) {
    for (int a = 0; a < 3; ++a)
      for (int n = -d.nmax[a]; n <= d.nmax[a]; ++n) {
        const double phase = kTwoPi * n * f[a];
        c[a][n + d.nmax[a]] = std::cos(phase);
        s[a][n + d.nmax[a]] = -std::sin(phase);
      }
    for (const DirectSum::Column& col : d.columns) {
      // exy = exp(-i (kx x + ky y)), then times exp(-i kz z) for each n_z of the column.
      const double ax = c[0][col.nx + d.nmax[0]], bx = s[0][col.nx + d.nmax[0]];
      const double ay = c[1][col.ny + d.nmax[1]], by = s[1][col.ny + d.nmax[1]];
      const double exr = ax * ay - bx * by, exi = ax * by + bx * ay;
      const double* cz = c[2].data() + d.nmax[2];
      const double* sz = s[2].data() + d.nmax[2];
      double* r = re.data() + col.offset;
      double* i = im.data() + col.offset;
      for (int nz = col.nz_lo; nz <= col.nz_hi; ++nz) {
        r[nz - col.nz_lo] += exr * cz[nz] - exi * sz[nz];
        i[nz - col.nz_lo] += exr * sz[nz] + exi * cz[nz];
      }
    }
  }
  const double n = static_cast<double>(frac.size());
  std::vector<double> out(nk);
  for (std::size_t q = 0; q < nk; ++q) out[q] = (re[q] * re[q] + im[q] * im[q]) / n;
  return out;
}

// Spread unit weights on the M^3 grid (nodes at fractional i / M) with the CIC or TSC window.
void AssignToGrid(const std::vector<Vec3>& frac, int M, MassAssignment window,
                  detail::FftwRealToComplex3d& grid) {
  grid.Clear();
  const int width = window == MassAssignment::kCic ? 2 : 3;
  for (const Vec3& f : frac) {
    int node[3][3];
    double w[3][3];
    for (int a = 0; a < 3; ++a) {
      const double u = f[a] * M;
      if (window == MassAssignment::kCic) {
        const double i0 = std::floor(u), t = u - i0;
        node[a][0] = static_cast<int>(i0) % M;
        node[a][1] = (node[a][0] + 1) % M;
        w[a][0] = 1.0 - t;
        w[a][1] = t;
      } else {
        const double i0 = std::floor(u + 0.5), t = u - i0;  // t in [-1/2, 1/2)
        const int i = static_cast<int>(i0);
        node[a][0] = (i - 1 + M) % M;
        node[a][1] = i % M;
        node[a][2] = (i + 1) % M;
        w[a][0] = 0.5 * (0.5 - t) * (0.5 - t);
        w[a][1] = 0.75 - t * t;
        w[a][2] = 0.5 * (0.5 + t) * (0.5 + t);
      }
    }
    for (int p = 0; p < width; ++p)
      for (int q = 0; q < width; ++q) {
        const double wpq = w[0][p] * w[1][q];
        for (int r = 0; r < width; ++r) grid.Real(node[0][p], node[1][q], node[2][r]) += wpq * w[2][r];
      }
  }
}

// FFT route: S_fft(k) = |rho_grid(k)|^2 / (N W(k)^2) for 0 < |k| < pi M / L_max, binned.
StructureFactorShells FftStructureFactor(const std::vector<Vec3>& frac, const Vec3& L,
                                         const StructureFactorOptions& o, double dk) {
  const int M = o.grid;
  detail::FftwRealToComplex3d grid(M, M, M);
  AssignToGrid(frac, M, o.window, grid);
  grid.Execute();

  const double power = o.window == MassAssignment::kCic ? 2.0 : 3.0;
  const double l_max = std::max(L[0], std::max(L[1], L[2]));
  const double k_ny = M_PI * M / l_max;
  const double limit = k_ny * k_ny * (1.0 - 1e-12);
  // Per axis and grid index: signed mode number n, k_a^2 and the window factor sinc^p(pi n / M).
  std::vector<int> n_of(M);
  std::vector<double> k2[3], win[3];
  for (int i = 0; i < M; ++i) n_of[i] = i <= M / 2 ? i : i - M;
  for (int a = 0; a < 3; ++a) {
    k2[a].resize(M);
    win[a].resize(M);
    for (int i = 0; i < M; ++i) {
      const double k = kTwoPi * n_of[i] / L[a];
      const double x = M_PI * n_of[i] / M;
      k2[a][i] = k * k;
      win[a][i] = n_of[i] == 0 ? 1.0 : std::pow(std::sin(x) / x, power);
    }
  }
  const double n = static_cast<double>(frac.size());
  ShellAccumulator shells(dk);
  for (int a = 0; a < M; ++a)
    for (int b = 0; b < M; ++b)
      for (int c = 0; c < M / 2; ++c) {
        if (a == M / 2 || b == M / 2) continue;  // Nyquist planes: the sign of n is ambiguous
        const double kk = k2[0][a] + k2[1][b] + k2[2][c];
        if (kk == 0.0 || !(kk < limit)) continue;
        const double* z = grid.Complex(a, b, c);
        const double w = win[0][a] * win[1][b] * win[2][c];
        const double s = (z[0] * z[0] + z[1] * z[1]) / (n * w * w);
        // c > 0 stands for itself and its conjugate -k (not stored by r2c); c = 0 is stored whole.
        shells.Add(std::sqrt(kk), s, c == 0 ? 1 : 2);
      }
  return shells.Shells();
}

}  // namespace

// ---------------------------------------------------------------------------------------------

bool RadialDistributionOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (!FinitePositive(bin_width)) {
    s << "g(r): bin width must be finite and > 0 (got " << bin_width << " d)";
    return Fail(why, s.str());
  }
  if (!FinitePositive(r_max)) {
    s << "g(r): r_max must be finite and > 0 (got " << r_max << " d)";
    return Fail(why, s.str());
  }
  if (bin_width > r_max) {
    s << "g(r): bin width " << bin_width << " d is wider than r_max = " << r_max << " d";
    return Fail(why, s.str());
  }
  if (r_max / bin_width > kMaxGrBins) {
    s << "g(r): r_max / bin width = " << r_max / bin_width << " bins exceeds the limit of "
      << kMaxGrBins;
    return Fail(why, s.str());
  }
  return true;
}

RadialDistribution ComputeRadialDistribution(const Packing& packing,
                                             const RadialDistributionOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  CheckOrthorhombicPacking(packing, "g(r)");

  RadialDistribution out;
  const std::size_t n = packing.size();
  const Vec3 L = packing.box.Lengths();
  const double l_min = L.minCoeff();
  const double d = 2.0 * packing.MeanRadius();
  const double dr = options.bin_width * d;
  const std::size_t bins = static_cast<std::size_t>(std::floor(options.r_max / options.bin_width * (1.0 + 1e-12)));
  const double r_max = bins * dr;
  if (r_max > 0.5 * l_min * (1.0 + 1e-12)) {
    std::ostringstream s;
    s << "g(r): r_max = " << options.r_max << " d = " << r_max << " m exceeds half the shortest box length ("
      << 0.5 * l_min << " m = " << 0.5 * l_min / d << " d); lower r_max or use a larger packing";
    throw Error(s.str());
  }
  out.bin_width = dr;
  out.mean_diameter = d;
  out.number_density = n / packing.box.Volume();

  // Ordered pairs i != j: each unordered pair found once adds 2 to its bin.
  std::vector<double> counts(bins, 0.0);
  CellList cells(packing.box, packing.position, r_max);
  cells.ForEachPair([&](std::size_t, std::size_t, const Vec3& v) {
    const std::size_t b = static_cast<std::size_t>(v.norm() / dr);
    if (b < bins) counts[b] += 2.0;
  });

  out.r.resize(bins);
  out.g.resize(bins);
  out.cumulative.resize(bins);
  double running = 0.0;
  for (std::size_t b = 0; b < bins; ++b) {
    const double lo = b * dr, hi = (b + 1) * dr;
    const double shell = 4.0 * M_PI / 3.0 * (hi * hi * hi - lo * lo * lo);
    out.r[b] = lo + 0.5 * dr;
    out.g[b] = counts[b] / (n * out.number_density * shell);
    running += counts[b];
    out.cumulative[b] = running / n;
  }
  out.contact = FindPeak(out, 0.9 * d, 1.1 * d);
  out.second_sqrt3 = FindPeak(out, 1.6 * d, 1.85 * d);
  out.second_two = FindPeak(out, 1.9 * d, 2.1 * d);
  return out;
}

// ---------------------------------------------------------------------------------------------

const char* MassAssignmentName(MassAssignment w) { return w == MassAssignment::kCic ? "CIC" : "TSC"; }

bool StructureFactorOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (!std::isfinite(k_max) || !(k_max >= 1.0)) {
    s << "S(k): k_max must be finite and >= 1 (units of 2 pi / L_min; got " << k_max << ")";
    return Fail(why, s.str());
  }
  if (!std::isfinite(bin_width) || !(bin_width >= kMinShellWidth)) {
    s << "S(k): shell width must be finite and >= " << kMinShellWidth << " (units of 2 pi / L_min; got "
      << bin_width << ")";
    return Fail(why, s.str());
  }
  if (grid < 8 || grid % 2 != 0 || grid > kMaxGrid) {
    s << "S(k): FFT grid must be even and in [8, " << kMaxGrid << "] (got " << grid << ")";
    return Fail(why, s.str());
  }
  if (window != MassAssignment::kCic && window != MassAssignment::kTsc)
    return Fail(why, "S(k): unknown mass-assignment window (CIC or TSC)");
  if (fit_shells < 2) {
    s << "S(k): the small-k fit needs at least 2 shells (got fit_shells = " << fit_shells << ")";
    return Fail(why, s.str());
  }
  return true;
}

StructureFactor ComputeStructureFactor(const Packing& packing, const StructureFactorOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  CheckOrthorhombicPacking(packing, "S(k)");

  const Vec3 L = packing.box.Lengths();
  const double l_min = L.minCoeff(), l_max = L.maxCoeff();
  const double unit = kTwoPi / l_min;
  const double k_max = options.k_max * unit;
  // Half-space vector count ~ (1/2) (4 pi / 3) k_max^3 V / (2 pi)^3; refuse absurd requests.
  const double estimate = 2.0 * M_PI / 3.0 * std::pow(options.k_max, 3) * packing.box.Volume() / std::pow(l_min, 3);
  if (estimate > kMaxDirectVectors) {
    std::ostringstream s;
    s << "S(k): k_max = " << options.k_max << " (2 pi / L_min) needs ~" << estimate
      << " wave vectors in the direct sum (limit " << kMaxDirectVectors << "); lower k_max and use the FFT route";
    throw Error(s.str());
  }

  StructureFactor out;
  out.grid = options.grid;
  out.window = MassAssignmentName(options.window);
  out.bin_width = options.bin_width * unit;
  out.fft_nyquist = M_PI * options.grid / l_max;
  const std::vector<Vec3> frac = FractionalPositions(packing);

  // Direct route.
  const DirectSum vectors = DirectVectors(L, k_max);
  const std::vector<double> s_direct = DirectStructureFactor(frac, vectors);
  ShellAccumulator direct(out.bin_width);
  double k2_min = vectors.k2.empty() ? 0.0 : *std::min_element(vectors.k2.begin(), vectors.k2.end());
  double s_min_sum = 0.0;
  std::size_t s_min_count = 0;
  for (std::size_t q = 0; q < s_direct.size(); ++q) {
    direct.Add(std::sqrt(vectors.k2[q]), s_direct[q], 2);  // k and -k
    if (vectors.k2[q] <= k2_min * (1.0 + 1e-9)) {
      s_min_sum += s_direct[q];
      ++s_min_count;
    }
  }
  out.direct = direct.Shells();
  out.k_min = std::sqrt(k2_min);
  out.s_kmin = s_min_count ? s_min_sum / s_min_count : 0.0;

  const std::size_t fit = static_cast<std::size_t>(options.fit_shells);
  if (out.direct.k.size() < fit) {
    std::ostringstream s;
    s << "S(k): the small-k fit needs " << fit << " shells but k_max = " << options.k_max
      << " (2 pi / L_min) gives " << out.direct.k.size() << "; raise k_max or lower fit_shells";
    throw Error(s.str());
  }
  const LinearFit line = FitLine(std::vector<double>(out.direct.k.begin(), out.direct.k.begin() + fit),
                                 std::vector<double>(out.direct.s.begin(), out.direct.s.begin() + fit));
  out.slope = line.slope;
  out.intercept = line.intercept;

  // FFT route.
  if (options.fft) {
    const auto start = std::chrono::steady_clock::now();
    out.fft = FftStructureFactor(frac, L, options, out.bin_width);
    out.fft_seconds = Since(start);
  }
  return out;
}

}  // namespace jampack
