#include "jampack/analysis/power_law.h"

#include "jampack/analysis/fit.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

namespace jampack {
namespace {

std::size_t DistinctCount(const std::vector<double>& x) {
  return std::set<double>(x.begin(), x.end()).size();
}

void Validate(const std::vector<double>& x, const std::vector<double>& y, std::size_t min_distinct,
              const PowerLawOptions& options, const char* what) {
  std::ostringstream s;
  if (x.size() != y.size()) {
    s << what << ": " << x.size() << " x values but " << y.size() << " y values";
  } else if (x.size() < 3) {
    s << what << " needs at least 3 points (got " << x.size() << ")";
  } else if (options.bootstrap < 0) {
    s << what << ": bootstrap must be >= 0 (got " << options.bootstrap << ")";
  } else {
    for (std::size_t k = 0; k < x.size(); ++k) {
      if (!std::isfinite(x[k]) || !std::isfinite(y[k])) {
        s << what << ": point " << k << " is not finite (" << x[k] << ", " << y[k] << ")";
        break;
      }
      if (!(y[k] > 0.0)) {
        s << what << ": y must be > 0 (point " << k << ": y = " << y[k] << ")";
        break;
      }
    }
    if (s.str().empty() && DistinctCount(x) < min_distinct)
      s << what << " needs at least " << min_distinct << " distinct x values (got "
        << DistinctCount(x) << ")";
  }
  if (!s.str().empty()) throw Error(s.str());
}

struct LogLine {
  double slope = 0.0, intercept = 0.0, sse = 0.0;
};

// OLS of log y on log(x - c) (centred sums); requires c < min x.
LogLine FitLogLine(const std::vector<double>& x, const std::vector<double>& logy, double c) {
  const std::size_t n = x.size();
  double tm = 0.0, lm = 0.0;
  std::vector<double> t(n);
  for (std::size_t k = 0; k < n; ++k) {
    t[k] = std::log(x[k] - c);
    tm += t[k];
    lm += logy[k];
  }
  tm /= n;
  lm /= n;
  double stt = 0.0, stl = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    stt += (t[k] - tm) * (t[k] - tm);
    stl += (t[k] - tm) * (logy[k] - lm);
  }
  LogLine r;
  r.slope = stt > 0.0 ? stl / stt : 0.0;
  r.intercept = lm - r.slope * tm;
  for (std::size_t k = 0; k < n; ++k) {
    const double e = logy[k] - r.intercept - r.slope * t[k];
    r.sse += e * e;
  }
  return r;
}

struct Profile {
  const std::vector<double>* x;
  const std::vector<double>* logy;
  double xmin;
};

double ProfileObjective(unsigned n, const double* u, double* grad, void* data) {
  (void)n;
  if (grad) grad[0] = 0.0;
  const Profile* p = static_cast<const Profile*>(data);
  const double c = p->xmin - std::exp(u[0]);
  if (!(c < p->xmin)) return std::numeric_limits<double>::max();
  return FitLogLine(*p->x, *p->logy, c).sse;
}

struct Core {
  double A = 0.0, b = 0.0, x_c = 0.0, sse = 0.0;
  bool at_bound = false;
};

Core FitFree(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> logy(y.size());
  for (std::size_t k = 0; k < y.size(); ++k) logy[k] = std::log(y[k]);
  const double xmin = *std::min_element(x.begin(), x.end());
  const double xmax = *std::max_element(x.begin(), x.end());
  const double spread = xmax - xmin;
  const double umin = std::log(spread * 1e-8), umax = std::log(spread * 1e4);
  Profile prof{&x, &logy, xmin};
  const int grid = 121;
  const double du = (umax - umin) / (grid - 1);
  double best_u = umin, best = std::numeric_limits<double>::infinity();
  for (int g = 0; g < grid; ++g) {
    double u = umin + du * g;
    const double f = ProfileObjective(1, &u, nullptr, &prof);
    if (f < best) {
      best = f;
      best_u = u;
    }
  }
  nlopt::opt opt(nlopt::LN_NELDERMEAD, 1);
  opt.set_min_objective(ProfileObjective, &prof);
  opt.set_lower_bounds(std::vector<double>{umin});
  opt.set_upper_bounds(std::vector<double>{umax});
  opt.set_initial_step(std::vector<double>{0.5 * du});
  opt.set_xtol_abs(1e-13);
  opt.set_ftol_abs(0.0);
  opt.set_maxeval(4000);
  std::vector<double> u{best_u};
  double f = best;
  try {
    opt.optimize(u, f);
  } catch (const std::exception&) {
    // roundoff_limited and similar: keep the best point NLopt reached (u is updated in place)
    // unless it is worse than the scan.
    double uu = u[0];
    f = ProfileObjective(1, &uu, nullptr, &prof);
    if (!(f <= best)) {
      u[0] = best_u;
      f = best;
    }
  }
  Core r;
  r.x_c = xmin - std::exp(u[0]);
  const LogLine l = FitLogLine(x, logy, r.x_c);
  r.A = std::exp(l.intercept);
  r.b = l.slope;
  r.sse = l.sse;
  r.at_bound = u[0] >= umax - du || u[0] <= umin + du;
  return r;
}

Core FitFixed(const std::vector<double>& x, const std::vector<double>& y, double x_c) {
  std::vector<double> t(x.size()), l(y.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    t[k] = std::log(x[k] - x_c);
    l[k] = std::log(y[k]);
  }
  const LinearFit f = FitLine(t, l);
  Core r;
  r.A = std::exp(f.intercept);
  r.b = f.slope;
  r.x_c = x_c;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double e = l[k] - f.intercept - f.slope * t[k];
    r.sse += e * e;
  }
  return r;
}

template <class FitFn>
PowerLawFit Bootstrap(const std::vector<double>& x, const std::vector<double>& y,
                      std::size_t min_distinct, const PowerLawOptions& options, FitFn fit) {
  const Core c = fit(x, y);
  PowerLawFit out;
  out.A = c.A;
  out.b = c.b;
  out.x_c = c.x_c;
  out.at_bound = c.at_bound;
  out.points = x.size();
  out.rms_log_residual = std::sqrt(c.sse / x.size());
  if (options.bootstrap == 0) return out;
  Rng rng(options.seed);
  const std::size_t n = x.size();
  double sa = 0.0, saa = 0.0, sb = 0.0, sbb = 0.0, sc = 0.0, scc = 0.0;
  std::vector<double> bx(n), by(n);
  for (int r = 0; r < options.bootstrap; ++r) {
    for (int attempt = 0;; ++attempt) {
      for (std::size_t k = 0; k < n; ++k) {
        const std::size_t j = static_cast<std::size_t>(rng.Below(n));
        bx[k] = x[j];
        by[k] = y[j];
      }
      if (DistinctCount(bx) >= min_distinct) break;
      if (attempt > 10000) throw Error("power-law fit: bootstrap could not draw a usable resample");
    }
    const Core s = fit(bx, by);
    sa += s.A; saa += s.A * s.A;
    sb += s.b; sbb += s.b * s.b;
    sc += s.x_c; scc += s.x_c * s.x_c;
  }
  const double B = options.bootstrap;
  auto sd = [B](double s1, double s2) {
    if (B < 2) return 0.0;
    const double m = s1 / B;
    return std::sqrt(std::max(0.0, (s2 - B * m * m) / (B - 1)));
  };
  out.A_error = sd(sa, saa);
  out.b_error = sd(sb, sbb);
  out.x_c_error = sd(sc, scc);
  out.bootstrap_samples = options.bootstrap;
  return out;
}

}  // namespace

PowerLawFit FitPowerLaw(const std::vector<double>& x, const std::vector<double>& y,
                        const PowerLawOptions& options) {
  Validate(x, y, 3, options, "power-law fit");
  PowerLawFit f = Bootstrap(x, y, 3, options, FitFree);
  f.x_c_fixed = false;
  return f;
}

PowerLawFit FitPowerLawFixedXc(const std::vector<double>& x, const std::vector<double>& y,
                               double x_c, const PowerLawOptions& options) {
  Validate(x, y, 2, options, "power-law fit (fixed x_c)");
  const double xmin = *std::min_element(x.begin(), x.end());
  if (!std::isfinite(x_c) || !(x_c < xmin)) {
    std::ostringstream s;
    s << "power-law fit (fixed x_c): x_c must be finite and < min x = " << xmin << " (got " << x_c
      << ")";
    throw Error(s.str());
  }
  PowerLawFit f = Bootstrap(x, y, 2, options, [x_c](const std::vector<double>& a,
                                                    const std::vector<double>& b) {
    return FitFixed(a, b, x_c);
  });
  f.x_c_fixed = true;
  f.x_c_error = 0.0;
  return f;
}

nlohmann::json PowerLawFitJson(bool ok, const PowerLawFit& f, const std::string& message) {
  nlohmann::json j;
  j["ok"] = ok;
  j["message"] = message;
  if (!ok) return j;
  j["exponent"] = f.b;
  j["exponent_error"] = f.b_error;
  j["prefactor"] = f.A;
  j["prefactor_error"] = f.A_error;
  j["phi_c"] = f.x_c;
  j["phi_c_error"] = f.x_c_error;
  j["phi_c_fixed"] = f.x_c_fixed;
  j["at_bound"] = f.at_bound;
  j["rms_log_residual"] = f.rms_log_residual;
  j["points"] = f.points;
  j["bootstrap_samples"] = f.bootstrap_samples;
  return j;
}

}  // namespace jampack
