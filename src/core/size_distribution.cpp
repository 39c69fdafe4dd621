#include "jampack/core/size_distribution.h"

#include "jampack/core/error.h"
#include "jampack/core/limits.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace jampack {

bool SizeDistribution::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!std::isfinite(radius) || !(radius > 0.0)) return fail("radius must be finite and > 0 [m]");
  std::ostringstream range;
  range << "[" << limits::kMinRadius << ", " << limits::kMaxRadius << "] m";
  std::ostringstream ratio_limit;
  ratio_limit << limits::kMaxSizeRatio;
  if (!(radius >= limits::kMinRadius && radius <= limits::kMaxRadius))
    return fail("radius must be in " + range.str());
  // Largest/smallest radius the distribution can give (core/limits.h: kMaxSizeRatio).
  auto ratio_ok = [&](double lo, double hi) { return lo > 0.0 && hi / lo <= limits::kMaxSizeRatio; };
  switch (kind) {
    case Kind::kMonodisperse:
      return true;
    case Kind::kBidisperse:
      if (!(large_fraction >= 0.0 && large_fraction <= 1.0))
        return fail("bidisperse large-sphere fraction must be in [0, 1]");
      if (!std::isfinite(size_ratio) || !(size_ratio >= 1.0))
        return fail("bidisperse size ratio (large/small radius) must be >= 1");
      if (!(size_ratio <= limits::kMaxSizeRatio))
        return fail("bidisperse size ratio (large/small radius) must be in [1, " + ratio_limit.str() +
                    "] (the largest the hard-sphere engine handles)");
      if (!(radius * size_ratio <= limits::kMaxRadius)) return fail("large radius must be in " + range.str());
      return true;
    case Kind::kUniform:
      if (!(polydispersity >= 0.0 && polydispersity < 1.0 / std::sqrt(3.0)))
        return fail("uniform polydispersity (std/mean) must be in [0, 0.577) so radii stay > 0");
      if (!ratio_ok(1.0 - std::sqrt(3.0) * polydispersity, 1.0 + std::sqrt(3.0) * polydispersity))
        return fail("uniform polydispersity gives a size ratio max/min radius above " + ratio_limit.str() +
                    " (the largest the hard-sphere engine handles): use a width of at most 0.5659");
      return true;
    case Kind::kGaussian:
      if (!(polydispersity >= 0.0 && polydispersity < 1.0 / 3.0))
        return fail("gaussian polydispersity (std/mean) must be in [0, 1/3) so radii stay > 0");
      if (!ratio_ok(1.0 - 3.0 * polydispersity, 1.0 + 3.0 * polydispersity))
        return fail("gaussian polydispersity gives a size ratio max/min radius above " + ratio_limit.str() +
                    " (the largest the hard-sphere engine handles): use a width of at most 0.3267");
      return true;
    case Kind::kList:
      if (radii.empty()) return fail("radius list is empty");
      for (std::size_t i = 0; i < radii.size(); ++i)
        if (!std::isfinite(radii[i]) || !(radii[i] >= limits::kMinRadius && radii[i] <= limits::kMaxRadius)) {
          std::ostringstream s;
          s << "radius list entry " << i << " is " << radii[i] << " (must be in " << range.str() << ")";
          return fail(s.str());
        }
      {
        const auto [lo, hi] = std::minmax_element(radii.begin(), radii.end());
        if (!ratio_ok(*lo, *hi)) {
          std::ostringstream s;
          s << "radius list spans a size ratio max/min of " << *hi / *lo << ", above " << ratio_limit.str()
            << " (the largest the hard-sphere engine handles)";
          return fail(s.str());
        }
      }
      return true;
  }
  return fail("unknown size distribution");
}

std::vector<double> SizeDistribution::Sample(std::size_t n, Rng& rng) const {
  std::string why;
  if (!IsValid(&why)) throw Error("size distribution: " + why);
  std::vector<double> r(n, radius);
  switch (kind) {
    case Kind::kMonodisperse:
      break;
    case Kind::kBidisperse: {
      const std::size_t nl = static_cast<std::size_t>(std::llround(large_fraction * n));
      for (std::size_t i = 0; i < nl; ++i) r[i] = radius * size_ratio;
      for (std::size_t i = n; i > 1; --i) std::swap(r[i - 1], r[rng.Below(i)]);  // Fisher-Yates
      break;
    }
    case Kind::kUniform: {
      const double w = std::sqrt(3.0) * polydispersity;
      for (auto& x : r) x = radius * (1.0 + w * (2.0 * rng.Uniform() - 1.0));
      break;
    }
    case Kind::kGaussian:
      for (auto& x : r) {
        double z;
        do z = rng.Normal();
        while (std::abs(z) > 3.0);
        x = radius * (1.0 + polydispersity * z);
      }
      break;
    case Kind::kList:
      for (std::size_t i = 0; i < n; ++i) r[i] = radii[i % radii.size()];
      break;
  }
  return r;
}

SizeDistribution SizeDistribution::Parse(const std::string& spec, double radius) {
  SizeDistribution d;
  d.radius = radius;
  std::vector<std::string> parts;
  std::stringstream ss(spec);
  for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
  auto num = [&](std::size_t k) {
    try {
      std::size_t pos = 0;
      double v = std::stod(parts.at(k), &pos);
      if (pos != parts[k].size()) throw std::invalid_argument("");
      return v;
    } catch (...) {
      throw Error("--size-dist '" + spec + "': expected a number in field " + std::to_string(k + 1));
    }
  };
  if (parts.empty()) throw Error("--size-dist is empty");
  const std::string& k = parts[0];
  if (k == "mono" && parts.size() == 1) {
    d.kind = Kind::kMonodisperse;
  } else if (k == "bi" && parts.size() == 3) {
    d.kind = Kind::kBidisperse;
    d.large_fraction = num(1);
    d.size_ratio = num(2);
  } else if (k == "uniform" && parts.size() == 2) {
    d.kind = Kind::kUniform;
    d.polydispersity = num(1);
  } else if ((k == "gauss" || k == "gaussian") && parts.size() == 2) {
    d.kind = Kind::kGaussian;
    d.polydispersity = num(1);
  } else {
    throw Error("--size-dist '" + spec +
                "' not understood: use mono, bi:LARGE_FRACTION:RATIO, uniform:WIDTH or gauss:WIDTH");
  }
  std::string why;
  if (!d.IsValid(&why)) throw Error("--size-dist '" + spec + "': " + why);
  return d;
}

std::string SizeDistribution::Describe() const {
  std::ostringstream s;
  switch (kind) {
    case Kind::kMonodisperse: s << "mono"; break;
    case Kind::kBidisperse: s << "bi:" << large_fraction << ":" << size_ratio; break;
    case Kind::kUniform: s << "uniform:" << polydispersity; break;
    case Kind::kGaussian: s << "gauss:" << polydispersity; break;
    case Kind::kList: s << "list(" << radii.size() << ")"; break;
  }
  return s.str();
}

}  // namespace jampack
