#pragma once
// Event-driven hard-sphere molecular dynamics with Lubachevsky-Stillinger growth.
//
// Reduced units inside the stage: unit mass for every sphere (the equilibrium hard-sphere
// properties do not depend on the masses; equal masses keep wide size distributions fast),
// kT = 1, and a length unit in which the number density N/V is 1. Every diameter is
// d_i(t) = s(t) * R_i / <R>, with the mean diameter s(t) = s0 + growth_rate * t, so
// growth_rate = d<d>/dt in units of the thermal speed sqrt(kT/m) (the usual dimensionless
// LS compression rate, e.g. Skoge et al. 2006). The physical radii of the input State are kept;
// the box and positions are rescaled on output so that the packing fraction is the reached one.
#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"
#include "jampack/core/size_distribution.h"
#include "jampack/core/termination.h"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace jampack {

struct HardSphereOptions {
  // Growth rate of the mean diameter in units of the thermal speed (dimensionless). 0 gives
  // equilibrium hard-sphere dynamics. Default 1e-2 (fast: phi_J ~ 0.64 for monodisperse).
  double growth_rate = 1e-2;
  // Stop when phi reaches this value (0 = no phi target). Must be < 0.74 for monodisperse.
  double target_phi = 0.0;
  // Stop when the reduced pressure Z = PV/(NkT) of a sampling window exceeds this (0 = never).
  double jam_pressure = 1e12;
  // Budgets (0 = unlimited): events, reduced simulation time, wall-clock seconds.
  std::int64_t max_events = 0;
  double max_time = 0.0;
  double max_wall_seconds = 0.0;
  // Slow-down near jamming: once the reduced pressure exceeds slowdown_pressure (0 = never), the
  // growth rate becomes growth_rate * max(slowdown_floor, (slowdown_pressure / Z)^slowdown_exponent),
  // giving the contact network time to relax floppy modes (fixed-rate LS arrests hypostatic).
  double slowdown_pressure = 0.0;
  double slowdown_exponent = 0.5;
  double slowdown_floor = 0.01;
  // Above this the full rate resumes (0 = never; resuming early re-arrests the network).
  double slowdown_end_pressure = 0.0;
  // Velocities are rescaled to kT = 1 whenever the kinetic energy has drifted by more than this
  // fraction (growth pumps energy in; at zero growth it never drifts, so never rescales).
  double rescale_tolerance = 0.05;
  // A pressure sample (window) closes after this many collisions per particle.
  double window_collisions_per_particle = 5.0;
  // Free-volume fit of 1/Z against phi uses the windows with Z in [fit_min_pressure, fit_max_pressure].
  double fit_min_pressure = 1e2;
  double fit_max_pressure = 1e9;
  // Contact network at the end: relative gap below which two spheres touch.
  double contact_gap_tolerance = 1e-9;
  // Wall-clock interval between Reporter::OnCheckpoint snapshots [s] (0 = none). A snapshot is
  // taken at the first global synchronisation after the interval (every 20 collisions per
  // particle) and holds the packing at that moment (SI, as on output) plus, in
  // meta["hard_sphere_engine"], the engine's whole state (reduced positions and velocities,
  // particle order, counters, pressure windows and history).
  double checkpoint_seconds = 0.0;
  // Continue from such a snapshot (given as the state): the run then ends in the same bytes as
  // the uninterrupted run with the same options (Error if the state holds no engine state or it
  // was written with other trajectory-shaping options).
  bool resume = false;
  // Seed for the initial Maxwell-Boltzmann velocities.
  std::uint64_t seed = 1;

  bool IsValid(std::string* why) const;
};

struct PressureSample {
  double time = 0.0;     // reduced time at the end of the window
  double phi = 0.0;      // packing fraction at the end of the window
  double pressure = 0.0; // reduced pressure Z = PV/(NkT) over the window
  std::int64_t events = 0;
};

struct HardSphereSummary {
  Termination termination = Termination::kFailure;
  std::string message;
  double phi_initial = 0.0, phi = 0.0;
  double reduced_pressure = 0.0;       // Z of the last complete window
  double reduced_pressure_run = 0.0;   // Z over the whole run (use at zero growth)
  double phi_j_estimate = std::numeric_limits<double>::quiet_NaN();  // free-volume fit
  std::size_t fit_points = 0;
  // events = collisions + list_rebuilds (a particle left its bounding sphere).
  std::int64_t events = 0, collisions = 0, list_rebuilds = 0, rescales = 0, grid_rebuilds = 0;
  std::int64_t stale_predictions = 0;  // events found invalid when popped (partner had moved on)
  double reduced_time = 0.0;
  double wall_seconds = 0.0;
  double events_per_second = 0.0;
  // Momentum and energy bookkeeping (reduced units), for conservation checks.
  double max_momentum_per_particle = 0.0;  // |sum v| / N at the end
  double kinetic_energy_drift = 0.0;       // relative KE change since the last rescale, at the end
  std::vector<PressureSample> history;
  // Jamming verdict from the contact network at the end (rattlers removed recursively, < 4).
  std::size_t contacts_nonrattler = 0, nonrattlers = 0;
  long isostatic_excess = 0;  // N_c - [3(N'-1)+1]
  double contacts_per_nonrattler = 0.0;
  double rattler_fraction = 0.0;
  double min_relative_gap = 0.0;
  double q6 = 0.0;
  std::string verdict;  // one line: jammed/isostatic or not, how far, rattlers

  std::string BriefReport() const;
};

// Runs the stage on `state` (radii and positions in SI; spheres must not overlap). On return
// the state's box and positions are rescaled to the reached packing fraction (radii unchanged)
// and its contact list is the hard-sphere contact network.
HardSphereSummary RunHardSphere(const HardSphereOptions& options, State& state,
                                Reporter* reporter = nullptr);

// A random non-overlapping gas by random sequential addition (largest spheres first) in a cubic
// box sized so that the packing fraction is `phi` (<= 0.3). Radii in metres.
State MakeRandomGas(const std::vector<double>& radii, double phi, std::uint64_t seed);
// The same with n radii drawn from `dist` by Rng(seed) first (what `jampack generate --seed`
// does: one seed fixes sizes, positions and velocities).
State MakeRandomGas(const SizeDistribution& dist, std::size_t n, double phi, std::uint64_t seed);

// The JSON form of the stage's summary (generate --json and, without timings, the output's
// header): n, phi, reduced_pressure, phi_j_estimate, event counts and rate, wall_seconds, the
// contact network's figures, q6, seed, termination, verdict, box_m (the first box length [m]).
nlohmann::json HardSphereJson(const HardSphereSummary& s, const State& state, std::uint64_t seed);

}  // namespace jampack
