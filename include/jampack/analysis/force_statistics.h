#pragma once
// Statistics of contact-force magnitudes (physics.md section 5; seed paper Fig. 2).
//
// With f_c the M force magnitudes and x = f / <f>:
//   ratio          <f^2> / <f>^2
//   participation  Pi = (M sum_c q_c^2)^-1 with q_c = f_c / sum f  (= <f>^2 / <f^2> = 1 / ratio);
//                  1 for equal forces, 1/2 exactly for an exponential P(f).
//   histograms     P(x) on linear bins over [0, linear_max) and on logarithmic bins from the
//                  smallest to the largest positive x; P is a probability density normalised
//                  over all M forces: sum over bins of P * width = fraction of forces inside.
//   exponential    P(x) = A exp(-b x) fitted to the linear bins with x_centre >= tail_from;
//   Gaussian       P(x) = A exp(-(x - x0)^2 / (2 w^2)) fitted to all non-empty linear bins.
// Both fits are weighted least squares on ln P with weight = bin count (the Poisson variance
// of ln P is 1/count), so quality = sum count (ln P - fit)^2 / (bins - parameters) is a reduced
// chi-square: about 1 when the form describes the data, much larger when it does not.
// A Gaussian fit whose ln P curves upwards has no width: valid = false.
// The verdict (BetterFit) compares the two forms where the seed paper tells them apart, on the
// tail: tail_quality is the same reduced chi-square of each fitted form over the bins with
// x_centre >= tail_from (degrees of freedom = tail bins - the form's parameters).
#include <cstddef>
#include <string>
#include <vector>

namespace jampack {

struct ForceStatisticsOptions {
  int linear_bins = 25;      // bins of the linear histogram over [0, linear_max)
  double linear_max = 5.0;   // upper edge of the linear histogram, in units of <f>
  int log_bins = 20;         // bins of the logarithmic histogram (over the positive forces)
  double tail_from = 1.0;    // exponential fit over bins with centre >= tail_from * <f>
  bool IsValid(std::string* why) const;
};

struct ForceHistogram {
  std::vector<double> lo, hi, centre;  // bin edges and centre (arithmetic, or geometric for log bins), x = f/<f>
  std::vector<double> density;         // P(x)
  std::vector<std::size_t> count;
};

struct ForceFit {
  bool valid = false;
  double amplitude = 0.0;    // A
  double rate = 0.0;         // b of the exponential
  double centre = 0.0;       // x0 of the Gaussian
  double width = 0.0;        // w of the Gaussian
  double quality = 0.0;      // reduced chi-square of ln P over the fitted bins; NaN with < 1 degree of freedom
  double tail_quality = 0.0; // reduced chi-square over the tail bins (x >= tail_from); NaN likewise
  std::size_t bins = 0;      // bins used
};

struct ForceStatistics {
  std::size_t m = 0;              // forces (contacts)
  double mean = 0.0;              // <f> [N]
  double mean_square = 0.0;       // <f^2> [N^2]
  double max = 0.0;               // [N]
  double ratio = 0.0;             // <f^2> / <f>^2
  double participation = 0.0;     // Pi
  ForceHistogram linear, log;
  ForceFit exponential, gaussian;
  // "exponential" or "gaussian": the valid fit with the smaller tail_quality; "none" without one.
  std::string BetterFit() const;
};

// Throws Error for no forces, a negative or non-finite force, all forces zero, invalid options.
ForceStatistics ComputeForceStatistics(const std::vector<double>& forces,
                                       const ForceStatisticsOptions& options = {});

// Participation number straight from its definition (M sum q^2)^-1 (used to check the identity
// Pi = <f>^2/<f^2>). Throws Error like ComputeForceStatistics.
double ParticipationNumber(const std::vector<double>& forces);

}  // namespace jampack
