#pragma once
// Cundall–Strack discrete element method (DEM) for frictional Hertz–Mindlin spheres in a
// periodic orthorhombic box. SI units at the interface (m, s, kg, N, J, Pa).
//
// The model is LAMMPS's (29 Sep 2021) `pair_style granular` with
//   pair_coeff * * hertz/material E c_n nu tangential mindlin/force NULL x_t mu damping tsuji
// integrated like `fix nve/sphere` (the exact deck lives in ONE place: io/lammps_deck.h,
// LammpsPairCoeff()). Per contact i-j (n = (x_i - x_j)/r, unit vector from j to i, the
// branch convention of LAMMPS; delta = R_i + R_j - r the total overlap; R*, E*, G* from
// contact/material.h; one HertzEvaluator serves forces, stiffnesses and energies):
//   normal   F_ne = (4/3) E* sqrt(R*) delta^(3/2)                    (HertzEvaluator::Force)
//            F_nd = -c_n v_n,  v_n = (v_i - v_j).n,   F_n = F_ne + F_nd   (force on i: F_n n)
//   damping  a = sqrt(R* delta), m* = m_i m_j/(m_i+m_j);
//            kLogarithmic (default, physics.md §1): c_n = -2 sqrt(5/6) ln e / sqrt(ln^2 e + pi^2)
//              sqrt(m* k_n), k_n = 2 E* a: measured restitution = e within 1e-3 for v0 = 0.01-1 m/s.
//            kTsujiLammps: c_n = alpha(e) sqrt(m* (4/3) E* a) with
//              alpha(e) = 1.2728 - 4.2783 e + 11.087 e^2 - 22.348 e^3 + 27.467 e^4 - 18.022 e^5
//                         + 4.8218 e^6
//              (the Tsuji et al. 1992 fit that LAMMPS `damping tsuji` computes from e; fed e it
//              damps less than asked: measured 0.616 for e = 0.5, 0.928 for e = 0.9).
//            Both are sqrt(m* a) laws, so io/lammps_deck.h writes kLogarithmic as `damping tsuji`
//            with the e' that gives alpha(e') = beta(e) sqrt(3/2) (the same c_n).
//            e = 1 means no contact damping at all (c_n = 0; LAMMPS's polynomial would give
//            alpha(1) = 3e-4, so the deck then writes `damping velocity` with c_n = 0).
//   tangential (incremental Mindlin, LAMMPS `mindlin/force`): the history h [N] is the elastic
//            tangential force. Each step: if |h.n| > 1e-10 mu |F_n|, project h onto the current
//            tangent plane and rescale it to its old magnitude (LAMMPS's frame update; the
//            spin of the pair about n is not followed); then
//              h += -k_t v_t dt,   k_t = 8 G* a   (HertzEvaluator::TangentialStiffness)
//              v_t = (v_i - v_j) - v_n n - (R_i w_i + R_j w_j) x n   (slip velocity at contact)
//            F_t = h - c_t v_t, c_t = x_t c_n; if |F_t| > mu |F_n|: F_t -> mu |F_n| F_t/|F_t| and
//            h -> F_t + c_t v_t (the spring is rescaled to the Coulomb cap).
//            `mindlin` (the secant form, history = displacement) is NOT what this is; see
//            io/lammps_deck.h for why `mindlin/force` is the incremental Mindlin of physics.md.
//   torque   T_i = -l_i n x F_t, T_j = -l_j n x F_t, lever l = R - delta/2 (LAMMPS, default
//            lever_arm = kLammps) or l = R (kRadius: the lever the slip velocity uses, so that
//            the tangential force does exactly the work -F_t.v_t: use it for energy balances).
//   Velocity Verlet (fix nve/sphere): v += dt/2 F/m, w += dt/2 T/I (I = 2/5 m R^2), x += dt v,
//   rotation += dt w, then forces from x(t+dt), v(t+dt/2), w(t+dt/2) (history updated), then
//   v += dt/2 F/m, w += dt/2 T/I. m = rho 4/3 pi R^3. Positions are wrapped into [0, L) when
//   they leave it (coordinates inside are never touched).
//   Global damping (quasi-static relaxation): F -= gamma m v, T -= s gamma I w (s =
//   spin_damping_ratio, default 1) with the half-step velocities, applied after the contact
//   forces. With s = 10/3 it is LAMMPS's `fix langevin 0 0 1/gamma seed omega yes` (at zero
//   temperature the random force vanishes; LAMMPS 2021 damps the spin with (10/3) I / damp).
//
// Time step: dt_R = pi R_min sqrt(rho/G) / (0.1631 nu + 0.8766) (Rayleigh). time_step = 0 picks
// min(time_step_fraction dt_R, t_c/50) with t_c the Hertz contact time of the smallest pair at
// twice the largest initial speed. An explicit time_step > kDemMaxRayleighFraction dt_R
// (= 0.3) is refused (Error) unless allow_unstable.
//
// Contact history: kept per pair (i, j) (a pair can touch through one periodic image only: the
// Verlet list refuses boxes shorter than 2 (2 R_max + skin)); dropped when the pair separates.
// Read from and written to State::contacts: normal_force = total normal force F_n of the last
// force evaluation [N] (elastic + damping), tangential = h [N], shift = the current image of j.
// Start of a run (LAMMPS `run` setup): forces from the state without updating the history.
// Resume: if state.meta["dem"] exists (written by RunDem) the stored F_n and h of contacts that
// still overlap are used as the start forces as they are, so that N + N steps give the same
// positions, velocities and history bit for bit as 2N steps. Exact when tangential_damping = 0
// and global_damping = 0: otherwise the start forces use the full-step velocities where the
// uninterrupted run used the half-step ones (as a LAMMPS restart does). Otherwise F_n is
// recomputed from the overlap and the state's velocities.
// Grain order: the engine works on the grains sorted along a Morton (Z-order) curve of cells
// about one diameter wide, so that the pairs of a grain are close in memory; the order is
// stored in meta["dem"]["order"] (engine grain k = state grain order[k]) and a run on a state
// that carries a valid one reuses it (so that every grain sums its pair forces in the same order
// as in the uninterrupted run: the resume above stays bit for bit). Everything the caller sees
// (the state, contacts with i < j sorted by (i, j), frames) is in the state's own order; another
// order changes results at the round-off level only.
//
// Energy bookkeeping (summary and per-step frames), all [J]:
//   kinetic = sum 1/2 m v^2 + 1/2 I w^2;  elastic_normal = sum (8/15) E* sqrt(R*) delta^(5/2);
//   elastic_tangential = sum |h|^2 / (2 k_t) (the energy of the Mindlin spring at its current
//   stiffness); dissipated = per contact and step, minus the work the non-conservative contact
//   forces (normal damping, tangential force, their torques) did on the grains exactly as
//   velocity Verlet applies them (trapezoid of the old and new force on dx = v(t+dt/2) dt,
//   dtheta = w(t+dt/2) dt), minus the change of the spring energy (so it holds damping and
//   Coulomb slip; a contact that opens adds what is left in its spring), plus the global damping
//   work gamma (m v^2 + s I w^2) dt at the half-step velocities;
//   stiffness_change = sum |h|^2 (1/(2 k_t,new) - 1/(2 k_t,old)): the energy the incremental
//   Mindlin spring gains when k_t changes at fixed force (no work is done: an artefact of the
//   model, reported so that the balance closes). Balance:
//     kinetic + elastic_normal + elastic_tangential + dissipated - stiffness_change = initial
//   up to velocity Verlet's O(dt^2) error (measured 5e-7 relative at dt = 0.005 dt_R, 2e-6 at
//   0.01 dt_R, dense frictional run), and only with lever_arm = kRadius (the LAMMPS lever makes
//   the torque's work differ from -F_t.v_t by O(delta/R)).
// Box control: strain_rate (diagonal true strain rate [1/s], negative = compression) scales
//   the box each step after the drift, L_a -> L_a f_a with f_a = exp(strain_rate_a dt), and
//   remaps every position affinely, x_a -> x_a f_a (LAMMPS `fix deform ... remap x`); velocities
//   are the grains' velocities relative to that affine flow and are not changed (the remap does
//   no work on them). The work the box does on the grains is accumulated as
//     box_work += -sum_a ln(f_a) (W_aa(t) + W_aa(t+dt)) / 2,  W = sum_contacts F_ne n (x) d  [J]
//   (trapezoid of the virial of the elastic normal forces before and after the step: compression
//   against repulsive contacts is positive work). Only the Hertz overlap follows the affine
//   motion: damping and the tangential spring act on the grains' own velocities, so the remap
//   does no work on them. The balance becomes
//     kinetic + elastic_normal + elastic_tangential + dissipated - stiffness_change
//       = initial + box_work.
//   The affine part of the relative velocity at a contact neither loads the tangential spring
//   nor is damped (as in LAMMPS); for isotropic strain it is purely normal. With
//   affine_tangential it does both, as in the quasi-static stage, and W then includes the
//   tangential springs (h (x) d).
// Stress servo (DemOptions::servo, the box control that holds a stress): every step, after the
//   forces, the stress diagonal sigma_aa (virial + kinetic, compressive positive: exactly what
//   DemSummary::stress reports) sets the strain rate of the next step on each held axis a:
//     rate_a = clamp(gain (sigma_aa - target_a) / target_a, -max_rate, max_rate)
//   (below the target -> negative rate -> compression). servo.pressure > 0 holds p = tr(sigma)/3
//   with one isotropic rate instead. Axes not held follow strain_rate. The box work and the
//   energy balance above hold unchanged (the rate simply varies from step to step). A resumed
//   run recomputes the first rate from the resumed state's stress: the same one.
// Pressure: p = tr(sigma)/3, sigma = (1/V) [sum_contacts f (x) d + sum_i m v (x) v]
//   (f: total force on i from j, d = x_i - x_j(image); compressive positive).
// threads = 1: single-threaded. threads > 1: the pair loop runs on that many threads in chunks
// of whole grains (the pairs whose second grain lies in a later chunk are evaluated first, so
// that each grain still adds its pairs' terms in pair order); the ledger terms are gathered per
// grain and summed over the grains in order, so results are bit-identical for any thread count.
// Bit-reproducible.
#include "jampack/contact/material.h"
#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"
#include "jampack/core/types.h"
#include "jampack/core/termination.h"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace jampack {

// An explicit time step above this fraction of the Rayleigh time is refused (velocity Verlet on
// Hertz contacts of glass is stable to ~0.5 dt_R in our tests; 0.3 leaves a margin).
constexpr double kDemMaxRayleighFraction = 0.3;
// DemOptions::spin_damping_ratio of LAMMPS's fix langevin ... omega yes.
constexpr double kLammpsSpinDampingRatio = 10.0 / 3.0;

// Rayleigh time dt_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766) [s] for radius R [m].
double RayleighTime(const Material& material, double radius);
// Hertz head-on collision time t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5) [s] for two spheres of
// radii ri, rj [m] approaching at relative speed v [m/s] (> 0).
double HertzContactTime(const Material& material, double ri, double rj, double relative_speed);
// LAMMPS's Tsuji damping prefactor alpha(e) (see above), for e in (0, 1].
double TsujiAlpha(double restitution);

// One frame handed to DemOptions::on_frame (every output_every steps and at the end).
struct DemFrame {
  std::int64_t step = 0;              // steps done in this run
  double time = 0.0;                  // [s] since the start of the run
  Box box;                            // the box at this step (changes with a strain rate or servo) [m]
  const std::vector<Vec3>* position;  // [m], wrapped into the box
  const std::vector<Vec3>* velocity;  // [m/s]
  const std::vector<Vec3>* angular_velocity;  // [rad/s]
  const std::vector<Vec3>* force;     // total force on each particle [N] (contacts + damping)
  const std::vector<Vec3>* torque;    // total torque [N m]
  double kinetic = 0.0, elastic = 0.0, dissipated = 0.0;  // [J] (elastic: normal + tangential)
  double max_tangential_ratio = 0.0;  // max over contacts of |F_t| / (mu |F_n|) (0 if mu = 0)
  std::size_t contacts = 0;
  std::size_t sliding_contacts = 0;   // contacts at the Coulomb cap
};

// Stress-controlled box (see "Stress servo" above). Inactive unless pressure > 0 or some
// stress component > 0.
struct DemServo {
  double pressure = 0.0;        // target p [Pa] (> 0 holds p by isotropic strain; 0 = off)
  Vec3 stress = Vec3::Zero();   // targets of sigma_xx, sigma_yy, sigma_zz [Pa] (> 0 holds that axis; 0 = off)
  double max_rate = 0.0;        // largest |strain rate| [1/s] (> 0 when the servo is active)
  double gain = 0.0;            // strain rate per unit relative stress error [1/s]; 0 = 10 max_rate
  bool Active() const { return pressure > 0.0 || (stress.array() > 0.0).any(); }
  double Gain() const { return gain > 0.0 ? gain : 10.0 * max_rate; }
};

struct DemOptions {
  double time_step = 0.0;           // dt [s]; 0 = automatic (see above)
  double time_step_fraction = 0.1;  // automatic dt as a fraction of dt_R, in (0, 0.3]
  bool allow_unstable = false;      // accept an explicit dt > 0.3 dt_R (CLI --force)
  std::int64_t steps = 1000;        // number of time steps (>= 0)
  double restitution = 1.0;         // e in (0, 1]; 1 = no contact damping
  enum class Damping { kTsujiLammps, kLogarithmic };
  Damping damping = Damping::kLogarithmic;  // how c_n follows from e (see above)
  double tangential_damping = 0.0;  // x_t >= 0: c_t = x_t c_n (LAMMPS pair_coeff gamma_t)
  double global_damping = 0.0;      // gamma [1/s] >= 0: F -= gamma m v, T -= spin_damping_ratio gamma I w
  double spin_damping_ratio = 1.0;  // >= 0; kLammpsSpinDampingRatio = 10/3 is LAMMPS fix langevin omega yes
  Vec3 strain_rate = Vec3::Zero();  // diagonal box strain rate [1/s] (negative = compression; see above)
  DemServo servo;                   // stress-controlled box on top of strain_rate (off by default)
  enum class LeverArm { kLammps, kRadius };
  LeverArm lever_arm = LeverArm::kLammps;  // torque lever R - delta/2 (LAMMPS) or R
  // The affine flow of a strained box, strain_rate (.) d at a contact of branch d, counted in the
  // relative tangential velocity: it loads the tangential spring (and is damped by c_t), as in
  // the quasi-static stage, and the spring's virial joins the box work. Off (LAMMPS's remap x):
  // the affine part neither loads the spring nor is damped (see "Box control").
  bool affine_tangential = false;
  double skin = 0.0;                // Verlet skin [m]; 0 = 0.2 x mean radius
  int threads = 1;                  // threads of the force loop, in [1, 256] (results do not depend on it)
  std::int64_t output_every = 0;    // frames (on_frame, Reporter) every K steps; 0 = only at the end
  // Called with every frame; return false to stop the run (Termination::kUserStopped).
  std::function<bool(const DemFrame&)> on_frame;
  // Wall-clock interval between Reporter::OnCheckpoint snapshots [s] (0 = none). A snapshot is
  // the whole run state after a step: the State (contacts with their history, velocities) and
  // meta["dem"]["resume"] (step, time step, energy ledger). Taking one does not perturb the run.
  double checkpoint_seconds = 0.0;
  // Continue the run of a snapshot: the state must carry meta["dem"]["resume"] written with the
  // same `steps`; the run goes on from the snapshot's step with its time step and ledger, and
  // ends in the uninterrupted run's state and summary bit for bit (neighbor_builds and
  // wall_seconds aside).
  bool resume = false;

  bool IsValid(std::string* why) const;
};

// The time step RunDem uses for this state: options.time_step if > 0 (Error above the
// stability bound unless allow_unstable), else the automatic one. Options and material must be
// valid.
double DemTimeStep(const DemOptions& options, const Material& material, const State& state);

struct DemSummary {
  Termination termination = Termination::kFailure;
  std::string message;
  std::int64_t steps = 0;          // steps done
  double time_step = 0.0;          // dt used [s]
  double rayleigh_time = 0.0;      // dt_R of the smallest grain [s]
  double time = 0.0;               // simulated time of this run [s]
  double initial_energy = 0.0;     // kinetic + elastic at the start [J]
  double kinetic = 0.0;            // final kinetic energy (translation + rotation) [J]
  double elastic_normal = 0.0;     // final Hertz energy [J]
  double elastic_tangential = 0.0; // final Mindlin spring energy sum |h|^2/(2 k_t) [J]
  double dissipated = 0.0;         // damping + slip work during the run [J]
  double stiffness_change = 0.0;   // Mindlin spring energy from k_t changes (see above) [J]
  double box_work = 0.0;           // work done by the box (strain_rate, servo) on the grains [J]
  Vec3 strain_rate = Vec3::Zero(); // box strain rate of the last step [1/s] (the servo's, when active)
  double energy_error = 0.0;       // kinetic + elastic + dissipated - stiffness_change - initial - box_work [J]
  double max_overlap = 0.0;        // max over the run of delta / ((R_i + R_j)/2)
  std::size_t contacts = 0;        // touching pairs at the end
  std::size_t sliding_contacts = 0;  // of which at the Coulomb cap
  Mat3 stress = Mat3::Zero();      // final virial + kinetic stress [Pa], compressive positive
  double pressure = 0.0;           // tr(stress)/3 [Pa]
  std::size_t neighbor_builds = 0;
  double wall_seconds = 0.0;

  std::string BriefReport() const;
};

// Runs options.steps DEM steps on `state` (positions, velocities, angular velocities, rotations
// and contacts are updated; missing velocity arrays start at zero; meta["dem"] is set).
// Errors (jampack::Error, state untouched): invalid options, material or state, box not
// orthorhombic or too small for the neighbour search, dt above the stability bound.
DemSummary RunDem(const DemOptions& options, const Material& material, State& state,
                  Reporter* reporter = nullptr);

// The JSON form of a run's summary (`jampack dem --json`, jampack.dem): termination, steps,
// time step and time [s], energies [J], strain rate [1/s], stress diagonal and pressure [Pa],
// phi and box [m] of `state` (the run's end), counts, wall time and atom-steps per second.
nlohmann::json DemSummaryJson(const DemSummary& s, const State& state);

}  // namespace jampack
