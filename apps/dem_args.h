#pragma once
// Command-line options of the DEM engine, shared by `jampack dem` and `convert --to lammps`.
#include "jampack/contact/material.h"
#include "jampack/core/packing.h"
#include "jampack/dem/dem.h"
#include "jampack/stiffness/jamming_verdict.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace jampack::app {

struct DemArgs {
  std::int64_t steps = 1000;
  double dt = 0.0;                  // [s], 0 = automatic (0.1 dt_R)
  double restitution = 1.0;
  std::string damping = "logarithmic";  // logarithmic | lammps-tsuji
  double tangential_damping = 0.0;
  double global_damping = 0.0;      // [1/s]
  double spin_damping_ratio = 1.0;  // spin / translational global damping (10/3 = LAMMPS fix langevin)
  std::vector<double> strain_rate;  // [1/s] diagonal box strain rate x,y,z (empty = none)
  double servo_pressure = 0.0;      // [Pa] hold p (0 = off)
  std::vector<double> servo_stress; // [Pa] hold sigma_xx,yy,zz (0 = axis not held; empty = none)
  double servo_rate = 0.0;          // [1/s] largest |strain rate| of the servo
  double servo_gain = 0.0;          // [1/s] per unit relative error (0 = 10 x servo_rate)
  std::string lever = "lammps";     // lammps | radius
  bool affine_tangential = false;   // the box's affine flow loads the tangential springs (DemOptions)
  double skin = 0.0;                // [m], 0 = 0.2 x mean radius
  double friction = 0.0;
  bool force = false;
  int threads = 1;
  // Material (registered only with_material: convert has its own --shear-modulus, --poisson, --density).
  double shear_modulus = 29e9, poisson = 0.2, density = 2500.0;
  // Set by AddTo: an explicit --servo-pressure 0 is an error, not "off" (Options()).
  const CLI::Option* servo_pressure_opt = nullptr;

  void AddTo(CLI::App* c, bool with_material);
  DemOptions Options() const;  // validated (Error naming the option)
  Material MaterialFor(double shear_modulus, double poisson, double density) const;  // validated
  Material OwnMaterial() const { return MaterialFor(shear_modulus, poisson, density); }
  nlohmann::json ToJson() const;
  // The DEM options of ToJson() (e.g. a run's dem.json "options"); missing keys keep defaults.
  static DemArgs FromJson(const nlohmann::json& j);
  // The options an output state records: ToJson() with the law ("hertz") and `mat`, which
  // analyze, moduli and convert --to vtk read back.
  nlohmann::json OutputOptions(const Material& mat) const;
};


// The one verdict of a DEM state under the run's material (Hertz): frictionless, the isostatic
// count and normal-force balance; with friction and a tangential history, force and torque
// balance with the stored tangential forces and the frictional rattler rule
// (AssessFrictionalState).
JammingVerdict DemVerdict(const State& state, const Material& mat, double friction);

}  // namespace jampack::app
