#pragma once
// Power-law fits y = A (x - x_c)^b, e.g. pressure p(phi) or Z - Z_c versus phi above jamming.
//
//   FitPowerLaw            x_c free (x_c < min x): minimises the log-residuals
//                          S = sum_i (log y_i - log A - b log(x_i - x_c))^2.
//                          For a given x_c the optimal (log A, b) is an ordinary log-log line fit
//                          (closed form), so S is profiled over the single variable
//                          u = log(min x - x_c): a coarse scan of u over
//                          [log(spread * 1e-8), log(spread * 1e4)] (spread = max x - min x)
//                          followed by NLopt LN_NELDERMEAD on u from the best scan point.
//                          An optimum on the far end of the range (x_c -> -infinity, no
//                          curvature in the data) is reported through at_bound.
//   FitPowerLawFixedXc     x_c given: plain log-log FitLine of log y on log(x - x_c).
//
// Uncertainties: bootstrap over points (B resamples with replacement, seeded jampack::Rng,
// the same fit on every resample; resamples with fewer distinct x than the fit needs are
// redrawn); the reported errors are the standard deviations over the resamples.
// Inputs are rejected (Error) when: sizes differ, fewer than 3 points, a value is not finite,
// some y <= 0, fewer than 3 distinct x (2 for fixed x_c), fixed x_c >= min x, bootstrap < 0.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace jampack {

struct PowerLawOptions {
  int bootstrap = 200;          // resamples (0: no uncertainties)
  std::uint64_t seed = 12345;   // bootstrap Rng seed
};

struct PowerLawFit {
  double A = 0.0, b = 0.0, x_c = 0.0;
  double A_error = 0.0, b_error = 0.0, x_c_error = 0.0;  // bootstrap standard deviations
  bool x_c_fixed = false;
  bool at_bound = false;        // free x_c ended on the edge of the scanned range
  double rms_log_residual = 0.0;  // sqrt(S / n)
  std::size_t points = 0;
  int bootstrap_samples = 0;
};

PowerLawFit FitPowerLaw(const std::vector<double>& x, const std::vector<double>& y,
                        const PowerLawOptions& options = PowerLawOptions());
PowerLawFit FitPowerLawFixedXc(const std::vector<double>& x, const std::vector<double>& y,
                               double x_c, const PowerLawOptions& options = PowerLawOptions());

// The JSON form of a fit as sweep.json records it: ok, message and, when ok, exponent,
// prefactor, phi_c (x_c) with their errors, phi_c_fixed, at_bound, rms_log_residual, points,
// bootstrap_samples.
nlohmann::json PowerLawFitJson(bool ok, const PowerLawFit& f, const std::string& message);

}  // namespace jampack
