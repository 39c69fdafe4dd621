#include "jampack/contact/law.h"

#include "jampack/core/error.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace jampack {

bool ContactLaw::IsValid(std::string* why) const {
  std::ostringstream s;
  switch (kind) {
    case kHertz:
      return material.IsValid(why);
    case kHarmonic:
      if (!std::isfinite(epsilon) || !(epsilon > 0.0))
        s << "contact law: harmonic epsilon must be finite and > 0 J (got " << epsilon << ")";
      else if (!std::isfinite(alpha) || !(alpha > 1.0))
        s << "contact law: exponent alpha must be finite and > 1 (got " << alpha << ")";
      else
        return true;
      break;
    default:
      s << "contact law: unknown kind " << static_cast<int>(kind);
  }
  if (why) *why = s.str();
  return false;
}

bool ContactLaw::Evaluate(double ri, double rj, double delta, NormalResponse* out) const {
  if (kind == kHertz)
    return HertzEvaluator(EffectiveYoungModulus(material), EffectiveRadius(ri, rj)).Evaluate(delta, out);
  return HarmonicEvaluator(epsilon, ri + rj, alpha).Evaluate(delta, out);
}

std::string ContactLaw::Describe() const {
  char buf[160];
  if (kind == kHertz)
    std::snprintf(buf, sizeof buf, "hertz (G = %.6g Pa, nu = %.6g", material.shear_modulus, material.poisson);
  else
    std::snprintf(buf, sizeof buf, "harmonic (epsilon = %.6g J, alpha = %.6g", epsilon, alpha);
  return std::string(buf) + ")";
}

nlohmann::json ToJson(const ContactLaw& law) {
  return {{"kind", law.KindName()},
          {"shear_modulus_pa", law.material.shear_modulus},
          {"poisson", law.material.poisson},
          {"density_kg_m3", law.material.density},
          {"friction", law.material.friction},
          {"epsilon_j", law.epsilon},
          {"alpha", law.alpha}};
}

ContactLaw ContactLawFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw Error("contact law: expected a JSON object, got " + j.dump());
  auto number = [&](const char* key) {
    if (!j.contains(key) || !j[key].is_number())
      throw Error(std::string("contact law: '") + key + "' is missing or not a number");
    return j[key].get<double>();
  };
  ContactLaw law;
  if (!j.contains("kind") || !j["kind"].is_string())
    throw Error("contact law: 'kind' is missing or not a string (hertz or harmonic)");
  const std::string kind = j["kind"].get<std::string>();
  if (kind == "hertz")
    law.kind = ContactLaw::kHertz;
  else if (kind == "harmonic")
    law.kind = ContactLaw::kHarmonic;
  else
    throw Error("contact law: unknown kind '" + kind + "' (hertz or harmonic)");
  law.material.shear_modulus = number("shear_modulus_pa");
  law.material.poisson = number("poisson");
  law.material.density = number("density_kg_m3");
  law.material.friction = number("friction");
  law.epsilon = number("epsilon_j");
  law.alpha = number("alpha");
  std::string why;
  if (!law.IsValid(&why)) throw Error(why);
  return law;
}

}  // namespace jampack
