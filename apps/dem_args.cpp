#include "dem_args.h"

#include "common.h"
#include "jampack/analysis/contact_forces.h"
#include "soft_options.h"
#include "jampack/core/error.h"

namespace jampack::app {

void DemArgs::AddTo(CLI::App* c, bool with_material) {
  c->add_option("--steps", steps, "DEM: number of time steps (default 1000)");
  c->add_option("--dt", dt, "DEM: time step [s] (default 0 = automatic, 0.1 x the Rayleigh time)");
  c->add_option("--restitution", restitution, "DEM: restitution coefficient e in (0, 1] (default 1: no damping)");
  c->add_option("--damping-model", damping,
                "DEM: logarithmic (physics.md, measured e = input) or lammps-tsuji (LAMMPS's polynomial in e)");
  c->add_option("--tangential-damping", tangential_damping,
                "DEM: tangential damping coefficient / normal one (LAMMPS x_t, default 0)");
  c->add_option("--global-damping", global_damping, "DEM: background damping gamma [1/s] (-gamma m v, -s gamma I w)");
  c->add_option("--spin-damping-ratio", spin_damping_ratio,
                "DEM: s of the global spin damping (default 1; 3.3333333333333335 = LAMMPS fix langevin omega yes)");
  c->add_option("--strain-rate", strain_rate,
                "DEM: box strain rate [1/s] along x,y,z (true strain rate, negative = compression; affine remap)")
      ->delimiter(',')
      ->expected(3);
  servo_pressure_opt = c->add_option("--servo-pressure", servo_pressure,
                "DEM: hold the pressure p [Pa] (> 0, compressive positive) by isotropic box strain");
  c->add_option("--servo-stress", servo_stress,
                "DEM: hold sigma_xx,sigma_yy,sigma_zz [Pa] (> 0; 0 = that axis not held, follows --strain-rate)")
      ->delimiter(',')
      ->expected(3);
  c->add_option("--servo-rate", servo_rate, "DEM: largest strain rate of the servo [1/s] (> 0, required with a servo)");
  c->add_option("--servo-gain", servo_gain,
                "DEM: servo strain rate per unit relative stress error [1/s] (default 10 x --servo-rate)");
  c->add_option("--lever", lever, "DEM: torque lever arm: lammps (R - delta/2, default) or radius (R)");
  c->add_flag("--affine-tangential", affine_tangential,
              "DEM: the box's affine flow (--strain-rate, servo) loads the tangential springs, as in the quasi-static "
              "stage (default off: LAMMPS's remap x, where it does not)");
  c->add_option("--skin", skin, "DEM: neighbour-list skin [m] (default 0.2 x mean radius)");
  c->add_option("--friction", friction, "DEM: Coulomb friction coefficient mu (default 0)");
  c->add_option("--threads", threads, "DEM: threads of the force loop (default 1; results are bit-identical for any count)");
  c->add_flag("--force", force, "DEM: accept a time step above the stability bound 0.3 dt_R");
  if (with_material) {
    c->add_option("--shear-modulus", shear_modulus, "Grain shear modulus G [Pa] (default 29e9)");
    c->add_option("--poisson", poisson, "Grain Poisson ratio (default 0.2)");
    c->add_option("--density", density, "Grain density [kg/m^3] (default 2500)");
  }
}

DemOptions DemArgs::Options() const {
  DemOptions o;
  o.steps = steps;
  o.time_step = dt;
  o.restitution = restitution;
  if (damping == "logarithmic")
    o.damping = DemOptions::Damping::kLogarithmic;
  else if (damping == "lammps-tsuji")
    o.damping = DemOptions::Damping::kTsujiLammps;
  else
    throw Error("--damping-model must be logarithmic or lammps-tsuji (got '" + damping + "')");
  if (lever == "lammps")
    o.lever_arm = DemOptions::LeverArm::kLammps;
  else if (lever == "radius")
    o.lever_arm = DemOptions::LeverArm::kRadius;
  else
    throw Error("--lever must be lammps or radius (got '" + lever + "')");
  o.tangential_damping = tangential_damping;
  o.affine_tangential = affine_tangential;
  o.global_damping = global_damping;
  o.spin_damping_ratio = spin_damping_ratio;
  if (!strain_rate.empty()) {
    if (strain_rate.size() != 3) throw Error("--strain-rate needs three values x,y,z [1/s]");
    o.strain_rate = Vec3(strain_rate[0], strain_rate[1], strain_rate[2]);
  }
  RequirePositiveIfGiven(servo_pressure_opt, servo_pressure, "Pa");
  o.servo.pressure = servo_pressure;
  if (!servo_stress.empty()) {
    if (servo_stress.size() != 3) throw Error("--servo-stress needs three values x,y,z [Pa]");
    o.servo.stress = Vec3(servo_stress[0], servo_stress[1], servo_stress[2]);
  }
  o.servo.max_rate = servo_rate;
  o.servo.gain = servo_gain;
  if (o.servo.Active() && !(servo_rate > 0.0))
    throw Error("--servo-rate [1/s] (> 0) is required with --servo-pressure or --servo-stress");
  o.skin = skin;
  o.allow_unstable = force;
  o.threads = threads;
  std::string why;
  if (!o.IsValid(&why)) throw Error(why);
  return o;
}

Material DemArgs::MaterialFor(double g, double nu, double rho) const {
  Material m;
  m.shear_modulus = g;
  m.poisson = nu;
  m.density = rho;
  m.friction = friction;
  std::string why;
  if (!m.IsValid(&why)) throw Error(why);
  return m;
}

DemArgs DemArgs::FromJson(const nlohmann::json& j) {
  DemArgs a;
  auto get = [&](const char* key, auto& v) {
    if (j.contains(key)) j.at(key).get_to(v);
  };
  get("steps", a.steps);
  get("dt", a.dt);
  get("restitution", a.restitution);
  get("damping_model", a.damping);
  get("tangential_damping", a.tangential_damping);
  get("global_damping", a.global_damping);
  get("spin_damping_ratio", a.spin_damping_ratio);
  get("strain_rate", a.strain_rate);
  get("servo_pressure", a.servo_pressure);
  get("servo_stress", a.servo_stress);
  get("servo_rate", a.servo_rate);
  get("servo_gain", a.servo_gain);
  get("lever", a.lever);
  get("affine_tangential", a.affine_tangential);
  get("skin", a.skin);
  get("friction", a.friction);
  get("force", a.force);
  get("shear_modulus_pa", a.shear_modulus);
  get("poisson", a.poisson);
  get("density_kg_m3", a.density);
  return a;
}

nlohmann::json DemArgs::ToJson() const {
  return {{"steps", steps},
          {"dt", dt},
          {"restitution", restitution},
          {"damping_model", damping},
          {"tangential_damping", tangential_damping},
          {"global_damping", global_damping},
          {"spin_damping_ratio", spin_damping_ratio},
          {"strain_rate", strain_rate},
          {"servo_pressure", servo_pressure},
          {"servo_stress", servo_stress},
          {"servo_rate", servo_rate},
          {"servo_gain", servo_gain},
          {"lever", lever},
          {"affine_tangential", affine_tangential},
          {"skin", skin},
          {"friction", friction},
          {"force", force}};
}

nlohmann::json DemArgs::OutputOptions(const Material& mat) const {
  nlohmann::json opts = ToJson();
  opts["law"] = "hertz";  // read back by analyze, moduli, convert --to vtk (StateLawArgs)
  opts["shear_modulus_pa"] = mat.shear_modulus;
  opts["poisson"] = mat.poisson;
  opts["density_kg_m3"] = mat.density;
  return opts;
}


JammingVerdict DemVerdict(const State& state, const Material& mat, double friction) {
  ContactLaw law;
  law.kind = ContactLaw::kHertz;
  law.material = mat;
  if (friction > 0.0 && HasTangentialForces(state)) return AssessFrictionalState(state, law, friction);
  return StateVerdict(state.packing, law);
}

}  // namespace jampack::app
