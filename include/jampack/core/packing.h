#pragma once
// The description (box, radii) and state (positions, velocities, rotations, contact history)
// of a sphere packing as handed across the library interface. Units: SI (metres, m/s, rad).
#include "jampack/contact/law.h"
#include "jampack/core/box.h"
#include "jampack/core/types.h"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace jampack {

// Geometry of a packing: periodic box, per-particle radii [m] and centre positions [m].
struct Packing {
  Box box;
  std::vector<double> radius;
  std::vector<Vec3> position;

  std::size_t size() const { return radius.size(); }
  double SolidVolume() const;  // sum of 4/3 pi R^3 [m^3]
  double PackingFraction() const { return SolidVolume() / box.Volume(); }
  double MeanRadius() const;
  double MinRadius() const;
  double MaxRadius() const;
  // Checks sizes agree, radii finite and > 0, positions finite, box valid.
  bool IsValid(std::string* why) const;
};

// One contact of the contact network with whatever history a stage keeps for it.
struct Contact {
  Index i = 0, j = 0;          // particle indices, i < j
  Vec3 shift = Vec3::Zero();   // periodic image: r_j_image = r_j + h*shift (integers stored as doubles)
  double normal_force = 0.0;   // [N] (0 for hard-sphere contacts)
  // Tangential force on i [N] (on j the opposite): the Mindlin spring history of the frictional
  // stages (DEM, soft/frictional.h) and of imported LAMMPS pair forces; zero when frictionless.
  Vec3 tangential = Vec3::Zero();
};

// Everything a stage reads or writes: the packing plus optional dynamic state and contacts.
// Optional per-particle arrays are either empty or of size n.
struct State {
  Packing packing;
  std::vector<Vec3> velocity;          // [m/s]
  std::vector<Vec3> angular_velocity;  // [rad/s]
  std::vector<Vec3> rotation;          // accumulated rotation vector [rad]
  std::vector<Contact> contacts;
  // The contact law (normal law, grain material, Coulomb mu) of the forces in `contacts`: set by
  // the stage that computed them (soft protocols, jamming point, frictional stage, DEM), empty
  // for hard-sphere states and for files written before the state file recorded it. Commands
  // that evaluate forces of a state use it unless told otherwise.
  std::optional<ContactLaw> law;
  // Provenance: program version, command, options, seed, stage summaries. Written as the file
  // header; free-form but always an object.
  nlohmann::json meta = nlohmann::json::object();

  bool IsValid(std::string* why) const;
};

}  // namespace jampack
