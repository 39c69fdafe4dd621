#pragma once
// The contact law of a packing: which normal law its grains obey (Hertz with a material, or the
// harmonic/power-law potential) and the grain material (G, nu, density, Coulomb mu). It is a
// typed part of every soft or frictional State (State::law), written to and read from the state
// file's `law` line (io/state_file.h), so a later command knows the forces' law without
// guessing from the provenance. Its JSON form (ToJson / ContactLawFromJson) is the one every
// output records under "law". Units: SI (Pa, kg/m^3, J).
#include "jampack/contact/hertz.h"
#include "jampack/contact/material.h"

#include <nlohmann/json.hpp>

#include <string>

namespace jampack {

struct ContactLaw {
  enum Kind { kHertz, kHarmonic };
  Kind kind = kHertz;
  // kHertz: one material for every grain; E* and R* = R_i R_j/(R_i+R_j) per pair. The material's
  // friction mu is the Coulomb coefficient of the frictional stages (0: frictionless).
  Material material;
  // kHarmonic: V = (epsilon/alpha)(1 - r/sigma)^alpha, sigma = R_i + R_j.
  double epsilon = 1.0;  // energy scale [J]
  double alpha = 2.0;    // exponent (> 1): 2 harmonic, 2.5 Hertz-like

  bool IsValid(std::string* why) const;
  // The pair's normal response at total overlap delta [m] for radii ri, rj [m];
  // false (and zeros) when delta <= 0.
  bool Evaluate(double ri, double rj, double delta, NormalResponse* out) const;
  // "hertz" or "harmonic".
  const char* KindName() const { return kind == kHertz ? "hertz" : "harmonic"; }
  // The normal law in one line for messages, e.g. "hertz (G = 2.9e+10 Pa, nu = 0.2)" or
  // "harmonic (epsilon = 1e-09 J, alpha = 2)" (the friction is reported where it is used).
  std::string Describe() const;

  friend bool operator==(const ContactLaw& a, const ContactLaw& b) {
    return a.kind == b.kind && a.material.shear_modulus == b.material.shear_modulus &&
           a.material.poisson == b.material.poisson && a.material.density == b.material.density &&
           a.material.friction == b.material.friction && a.epsilon == b.epsilon && a.alpha == b.alpha;
  }
  friend bool operator!=(const ContactLaw& a, const ContactLaw& b) { return !(a == b); }
};

// {"kind": "hertz", "shear_modulus_pa", "poisson", "density_kg_m3", "friction", "epsilon_j",
// "alpha"}: every field, so the JSON reads back to the same law bit for bit.
nlohmann::json ToJson(const ContactLaw& law);
// The inverse of ToJson; throws Error naming the key that is missing or wrong, and when the
// law read is not valid.
ContactLaw ContactLawFromJson(const nlohmann::json& j);

}  // namespace jampack
