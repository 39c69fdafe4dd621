#include "jampack/core/packing.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace jampack {

double Packing::SolidVolume() const {
  double v = 0.0;
  for (double r : radius) v += r * r * r;
  return 4.0 / 3.0 * M_PI * v;
}

double Packing::MeanRadius() const {
  if (radius.empty()) return 0.0;
  double s = 0.0;
  for (double r : radius) s += r;
  return s / radius.size();
}
double Packing::MinRadius() const { return radius.empty() ? 0.0 : *std::min_element(radius.begin(), radius.end()); }
double Packing::MaxRadius() const { return radius.empty() ? 0.0 : *std::max_element(radius.begin(), radius.end()); }

bool Packing::IsValid(std::string* why) const {
  std::ostringstream s;
  std::string bw;
  if (!box.IsValid(&bw)) {
    if (why) *why = bw;
    return false;
  }
  if (radius.empty()) {
    if (why) *why = "packing has no particles (N = 0)";
    return false;
  }
  if (position.size() != radius.size()) {
    s << "packing has " << radius.size() << " radii but " << position.size() << " positions";
    if (why) *why = s.str();
    return false;
  }
  for (std::size_t i = 0; i < radius.size(); ++i) {
    if (!std::isfinite(radius[i]) || !(radius[i] > 0.0)) {
      s << "particle " << i << " has invalid radius " << radius[i] << " (must be finite and > 0)";
      if (why) *why = s.str();
      return false;
    }
    if (!AllFinite(position[i])) {
      s << "particle " << i << " has a non-finite position";
      if (why) *why = s.str();
      return false;
    }
  }
  return true;
}

bool State::IsValid(std::string* why) const {
  if (!packing.IsValid(why)) return false;
  const std::size_t n = packing.size();
  auto check = [&](const std::vector<Vec3>& v, const char* name) {
    if (v.empty()) return true;
    std::ostringstream s;
    if (v.size() != n) {
      s << name << " has " << v.size() << " entries for " << n << " particles";
      if (why) *why = s.str();
      return false;
    }
    for (std::size_t i = 0; i < n; ++i)
      if (!AllFinite(v[i])) {
        s << name << " of particle " << i << " is not finite";
        if (why) *why = s.str();
        return false;
      }
    return true;
  };
  if (!check(velocity, "velocity") || !check(angular_velocity, "angular velocity") ||
      !check(rotation, "rotation"))
    return false;
  for (std::size_t c = 0; c < contacts.size(); ++c) {
    const Contact& k = contacts[c];
    if (k.i < 0 || k.j < 0 || k.i >= Index(n) || k.j >= Index(n) || k.i == k.j) {
      std::ostringstream s;
      s << "contact " << c << " joins invalid particles " << k.i << " and " << k.j;
      if (why) *why = s.str();
      return false;
    }
  }
  std::string law_why;
  if (law && !law->IsValid(&law_why)) {
    if (why) *why = "law: " + law_why;
    return false;
  }
  return true;
}

}  // namespace jampack
