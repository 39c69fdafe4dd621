#include "jampack/analysis/force_statistics.h"

#include "jampack/core/error.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace jampack {
namespace {

void CheckForces(const std::vector<double>& forces) {
  if (forces.empty()) throw Error("force statistics: no contact forces (no contacts in the packing?)");
  double sum = 0.0;
  for (std::size_t c = 0; c < forces.size(); ++c) {
    if (!std::isfinite(forces[c]) || forces[c] < 0.0) {
      std::ostringstream s;
      s << "force statistics: force " << c << " is " << forces[c] << " (must be finite and >= 0)";
      throw Error(s.str());
    }
    sum += forces[c];
  }
  if (!(sum > 0.0)) throw Error("force statistics: all contact forces are zero");
}

// Weighted least squares of y on the polynomial 1, x, ..., x^degree; weights w.
// Returns the coefficients and the reduced chi-square sum w r^2 / (n - degree - 1).
struct PolyFit {
  Eigen::VectorXd coef;
  double reduced_chi2 = std::numeric_limits<double>::quiet_NaN();
};
PolyFit FitPolynomial(const std::vector<double>& x, const std::vector<double>& y,
                      const std::vector<double>& w, int degree) {
  const int n = static_cast<int>(x.size());
  Eigen::MatrixXd a(n, degree + 1);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    const double sw = std::sqrt(w[i]);
    double p = 1.0;
    for (int k = 0; k <= degree; ++k, p *= x[i]) a(i, k) = sw * p;
    b(i) = sw * y[i];
  }
  PolyFit fit;
  fit.coef = a.colPivHouseholderQr().solve(b);
  const int dof = n - degree - 1;
  if (dof > 0) fit.reduced_chi2 = (a * fit.coef - b).squaredNorm() / dof;
  return fit;
}

// Bins of h with at least one count and centre >= from: (centre, ln P, count).
void NonEmpty(const ForceHistogram& h, double from, std::vector<double>& x, std::vector<double>& y,
              std::vector<double>& w) {
  for (std::size_t k = 0; k < h.count.size(); ++k)
    if (h.count[k] > 0 && h.centre[k] >= from) {
      x.push_back(h.centre[k]);
      y.push_back(std::log(h.density[k]));
      w.push_back(static_cast<double>(h.count[k]));
    }
}

ForceFit FitExponential(const ForceHistogram& h, double from) {
  std::vector<double> x, y, w;
  NonEmpty(h, from, x, y, w);
  ForceFit f;
  f.bins = x.size();
  if (x.size() < 2) return f;
  const PolyFit p = FitPolynomial(x, y, w, 1);
  f.amplitude = std::exp(p.coef(0));
  f.rate = -p.coef(1);
  f.quality = p.reduced_chi2;
  f.valid = std::isfinite(f.rate);
  return f;
}

ForceFit FitGaussian(const ForceHistogram& h) {
  std::vector<double> x, y, w;
  NonEmpty(h, -std::numeric_limits<double>::infinity(), x, y, w);
  ForceFit f;
  f.bins = x.size();
  if (x.size() < 3) return f;
  const PolyFit p = FitPolynomial(x, y, w, 2);
  const double c0 = p.coef(0), c1 = p.coef(1), c2 = p.coef(2);
  f.quality = p.reduced_chi2;
  if (!(c2 < 0.0)) return f;  // ln P curves upwards: no Gaussian
  // ln P = c0 + c1 x + c2 x^2 = ln A - (x - x0)^2 / (2 w^2)
  f.width = std::sqrt(-1.0 / (2.0 * c2));
  f.centre = -c1 / (2.0 * c2);
  f.amplitude = std::exp(c0 - c1 * c1 / (4.0 * c2));
  f.valid = std::isfinite(f.amplitude) && std::isfinite(f.centre);
  return f;
}

// Reduced chi-square of ln P against the fitted form over the bins with centre >= from.
template <class Form>
double TailQuality(const ForceHistogram& h, double from, int parameters, Form ln_p) {
  std::vector<double> x, y, w;
  NonEmpty(h, from, x, y, w);
  const int dof = static_cast<int>(x.size()) - parameters;
  if (dof <= 0) return std::numeric_limits<double>::quiet_NaN();
  double chi2 = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) chi2 += w[k] * (y[k] - ln_p(x[k])) * (y[k] - ln_p(x[k]));
  return chi2 / dof;
}

}  // namespace

bool ForceStatisticsOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (linear_bins < 2) s << "force statistics: linear_bins must be >= 2 (got " << linear_bins << ")";
  else if (log_bins < 2) s << "force statistics: log_bins must be >= 2 (got " << log_bins << ")";
  else if (!std::isfinite(linear_max) || !(linear_max > 0.0))
    s << "force statistics: linear_max must be finite and > 0 (got " << linear_max << ")";
  else if (!std::isfinite(tail_from) || tail_from < 0.0 || tail_from >= linear_max)
    s << "force statistics: tail_from must be in [0, linear_max) (got " << tail_from << ")";
  if (s.str().empty()) return true;
  if (why) *why = s.str();
  return false;
}

std::string ForceStatistics::BetterFit() const {
  const bool e = exponential.valid && std::isfinite(exponential.tail_quality);
  const bool g = gaussian.valid && std::isfinite(gaussian.tail_quality);
  if (e && g) return exponential.tail_quality <= gaussian.tail_quality ? "exponential" : "gaussian";
  if (e) return "exponential";
  if (g) return "gaussian";
  return "none";
}

double ParticipationNumber(const std::vector<double>& forces) {
  CheckForces(forces);
  double sum = 0.0;
  for (double f : forces) sum += f;
  double q2 = 0.0;
  for (double f : forces) q2 += (f / sum) * (f / sum);
  return 1.0 / (static_cast<double>(forces.size()) * q2);
}

ForceStatistics ComputeForceStatistics(const std::vector<double>& forces, const ForceStatisticsOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  CheckForces(forces);

  ForceStatistics st;
  st.m = forces.size();
  const double m = static_cast<double>(st.m);
  for (double f : forces) {
    st.mean += f;
    st.mean_square += f * f;
    st.max = std::max(st.max, f);
  }
  st.mean /= m;
  st.mean_square /= m;
  st.ratio = st.mean_square / (st.mean * st.mean);
  st.participation = 1.0 / st.ratio;

  // Linear histogram over [0, linear_max).
  {
    ForceHistogram& h = st.linear;
    const int nb = options.linear_bins;
    const double dx = options.linear_max / nb;
    h.count.assign(nb, 0);
    for (double f : forces) {
      const double x = f / st.mean;
      const auto k = static_cast<long>(std::floor(x / dx));
      if (k >= 0 && k < nb) ++h.count[k];
    }
    for (int k = 0; k < nb; ++k) {
      h.lo.push_back(k * dx);
      h.hi.push_back((k + 1) * dx);
      h.centre.push_back((k + 0.5) * dx);
      h.density.push_back(static_cast<double>(h.count[k]) / (m * dx));
    }
  }
  // Logarithmic histogram from the smallest to the largest positive x (max in the last bin).
  {
    ForceHistogram& h = st.log;
    double xmin = std::numeric_limits<double>::infinity();
    for (double f : forces)
      if (f > 0.0) xmin = std::min(xmin, f / st.mean);
    const double xmax = st.max / st.mean;
    const int nb = options.log_bins;
    const double l0 = std::log(xmin);
    const double dl = xmax > xmin ? (std::log(xmax) - l0) / nb : 1.0;
    h.count.assign(nb, 0);
    for (double f : forces) {
      if (!(f > 0.0)) continue;
      auto k = static_cast<long>(std::floor((std::log(f / st.mean) - l0) / dl));
      k = std::clamp<long>(k, 0, nb - 1);
      ++h.count[k];
    }
    for (int k = 0; k < nb; ++k) {
      const double lo = std::exp(l0 + k * dl), hi = std::exp(l0 + (k + 1) * dl);
      h.lo.push_back(lo);
      h.hi.push_back(hi);
      h.centre.push_back(std::sqrt(lo * hi));
      h.density.push_back(static_cast<double>(h.count[k]) / (m * (hi - lo)));
    }
  }
  st.exponential = FitExponential(st.linear, options.tail_from);
  st.gaussian = FitGaussian(st.linear);
  const ForceFit& e = st.exponential;
  const ForceFit& g = st.gaussian;
  st.exponential.tail_quality = e.valid ? TailQuality(st.linear, options.tail_from, 2, [&](double x) {
    return std::log(e.amplitude) - e.rate * x;
  }) : std::numeric_limits<double>::quiet_NaN();
  st.gaussian.tail_quality = g.valid ? TailQuality(st.linear, options.tail_from, 3, [&](double x) {
    return std::log(g.amplitude) - (x - g.centre) * (x - g.centre) / (2.0 * g.width * g.width);
  }) : std::numeric_limits<double>::quiet_NaN();
  return st;
}

}  // namespace jampack
