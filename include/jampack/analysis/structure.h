#pragma once
// Pair structure of a periodic packing: the radial distribution function g(r) and the static
// structure factor S(k), the latter by an exact direct sum on the box's reciprocal lattice and
// by FFT of a gridded density. Orthorhombic boxes only (a triclinic box is an Error).
//
// Notation: N particles, box lengths L_x, L_y, L_z, V = L_x L_y L_z, number density rho = N/V,
// mean diameter d = 2 <R>. Every particle has weight 1 (number density, not volume weighted), and
// in a polydisperse packing g and S are the totals over all species.
//
// g(r): pair counts over ordered pairs i != j at minimum-image distance r_ij in the bin
//   [r_b, r_b + dr), normalised by the ideal-gas count,
//     g_b = n_b / (N rho V_b),   V_b = 4 pi / 3 ((r_b + dr)^3 - r_b^3)   (exact shell volume),
// so that an ideal gas gives g = 1 and  sum_{b' <= b} rho g_b' V_b' = (1/N) sum_{b' <= b} n_b'
// (the `cumulative` neighbour count) exactly: the discrete form of  int_0^r rho g 4 pi r'^2 dr'.
//
// S(k) = |rho_k|^2 / N,  rho_k = sum_j exp(-i k . r_j),  on the reciprocal-lattice vectors
//   k = 2 pi (n_x / L_x, n_y / L_y, n_z / L_z), n integer, k != 0
// (an ideal gas gives S = 1 on average; a perfect crystal S = N at its Bragg vectors). Values are
// averaged over shells |k| in [(b - 1/2) dk, (b + 1/2) dk), b = 0, 1, 2, ... (k = 0 itself left
// out); each shell reports the mean |k| of its vectors (not the shell centre) and the number of
// vectors, k and -k both counted (they carry the same S, so they are not independent samples).
//
// FFT route: particles are spread on an M^3 grid by a mass-assignment window (CIC: 2^3 nearest
// nodes, trilinear; TSC: 3^3 nodes, quadratic B-spline), the grid is transformed (FFTW r2c), and
//   S_fft(k) = |rho_grid(k)|^2 / (N W(k)^2),   W(k) = prod_a sinc^p(pi n_a / M),
// p = 2 (CIC) or 3 (TSC), sinc(x) = sin(x)/x, which undoes the window (Hockney & Eastwood 1988).
// Nothing else is subtracted. What remains is aliasing: grid modes collect rho(k + 2 pi M m / L)
// for integer vectors m != 0, weighted by W(k + ...)/W(k). For a disordered packing this adds
// about sum_{m != 0} W(k_m)^2 / W(k)^2 to S (S ~ 1 at the aliased wave numbers): at half the
// grid Nyquist k_Ny = pi M / L_max it is 1.5 % for CIC on an axis (sum_m sinc^4(pi (x + m)) =
// 1 - 2/3 sin^2(pi x)), less off axis, and 0.15 % for TSC; it grows towards k_Ny. The FFT route
// covers |k| < k_Ny (a complete sphere of modes); the direct route is the exact reference (use it
// for small k and hyperuniformity).
#include "jampack/core/packing.h"

#include <string>
#include <vector>

namespace jampack {

// ---------------------------------------------------------------------------------------------
// Radial distribution function
// ---------------------------------------------------------------------------------------------

struct RadialDistributionOptions {
  // Bin width in units of the mean diameter d. The default resolves the contact peak of a jammed
  // packing (width ~ overlap scale); use ~0.05 d for smooth curves of liquids.
  double bin_width = 0.002;
  // Largest distance in units of d; must be <= half the shortest box length. Bins cover
  // [0, floor(r_max / bin_width) * bin_width): a last partial bin is dropped.
  double r_max = 3.0;
  // True if valid (bin width and r_max finite and > 0, bin_width <= r_max), else false with a
  // one-line reason in *why.
  bool IsValid(std::string* why) const;
};

// One maximum of g found in a window of r (the first bin with the largest g in the window).
struct GrPeak {
  bool found = false;  // false if no bin centre lies in the window (r_max too small or bins too wide)
  double r = 0.0;      // bin centre [m]
  double g = 0.0;
};

struct RadialDistribution {
  std::vector<double> r;           // bin centres [m]
  std::vector<double> g;           // g(r) per bin
  std::vector<double> cumulative;  // mean number of neighbours closer than each bin's upper edge
  double bin_width = 0.0;          // [m]
  double number_density = 0.0;     // rho = N / V [1/m^3]
  double mean_diameter = 0.0;      // d = 2 <R> [m]
  // Maxima of g with bin centres in [0.9, 1.1] d (contact peak), [1.6, 1.85] d (first sub-peak of
  // the split second peak, near sqrt(3) d) and [1.9, 2.1] d (second sub-peak, near 2 d).
  GrPeak contact, second_sqrt3, second_two;
};

// g(r) of a valid packing in an orthorhombic box (cell list, O(N) for fixed r_max / d).
// Throws Error for an invalid packing, a triclinic box, bad options or r_max > L_min / 2.
RadialDistribution ComputeRadialDistribution(const Packing& packing,
                                             const RadialDistributionOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Structure factor
// ---------------------------------------------------------------------------------------------

enum class MassAssignment { kCic, kTsc };
const char* MassAssignmentName(MassAssignment w);  // "CIC" or "TSC"

struct StructureFactorOptions {
  // Direct sum over every reciprocal-lattice vector with 0 < |k| <= k_max, k_max in units of
  // 2 pi / L_min. Cost ~ N (2 pi / 3) (k_max L / 2 pi)^3 complex multiply-adds: the default 10
  // (about 2100 vectors in a cubic box) covers the small-k figures in ~0.4 s per 10^5 particles.
  // Raise it to compare with the FFT route at larger k.
  double k_max = 10.0;
  // Shell width dk in units of 2 pi / L_min (shells centred on multiples of dk), both routes.
  double bin_width = 1.0;
  // FFT grid M per axis (M^3 nodes, 8 bytes each): >= 8 and even. Modes up to |k| < pi M / L_max.
  int grid = 128;
  MassAssignment window = MassAssignment::kCic;
  // The small-k fit S = intercept + slope k uses the first `fit_shells` shells of the direct route
  // (>= 2; there must be that many shells below k_max).
  int fit_shells = 5;
  // Skip the FFT route (fft_* left empty) when only the direct sum is wanted.
  bool fft = true;
  // True if valid, else false with a one-line reason in *why.
  bool IsValid(std::string* why) const;
};

// Shell averages of S(k): one entry per non-empty shell, in increasing |k|.
struct StructureFactorShells {
  std::vector<double> k;            // mean |k| of the shell's vectors [1/m]
  std::vector<double> s;            // mean S over the shell
  std::vector<std::size_t> count;   // number of wave vectors in the shell (k and -k both counted)
};

struct StructureFactor {
  StructureFactorShells direct;  // exact direct sum, |k| <= k_max
  StructureFactorShells fft;     // FFT route, |k| < pi M / L_max (empty if options.fft is false)
  int grid = 0;                  // M
  std::string window;            // "CIC" or "TSC"
  double bin_width = 0.0;        // shell width dk [1/m]
  double fft_nyquist = 0.0;      // pi M / L_max [1/m]
  // Hyperuniformity figures (direct route): S averaged over the vectors of smallest |k|
  // (2 pi / L_max), and the least-squares line S = intercept + slope k over the first fit_shells
  // shells (mean k, mean S of each shell).
  double k_min = 0.0;            // [1/m]
  double s_kmin = 0.0;
  double slope = 0.0;            // [m]
  double intercept = 0.0;
  // Wall time of the FFT route (assignment, FFT, deconvolution and binning) [s]: the only field
  // that is not bit-reproducible.
  double fft_seconds = 0.0;
};

// S(k) of a valid packing in an orthorhombic box, direct route and (unless disabled) FFT route.
// Throws Error for an invalid packing, a triclinic box, bad options, too few shells for the fit,
// or an FFTW planning / allocation failure.
StructureFactor ComputeStructureFactor(const Packing& packing,
                                       const StructureFactorOptions& options = {});

}  // namespace jampack
