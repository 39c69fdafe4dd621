#pragma once
// The frictional quasi-static stage: Hertz normal forces and Mindlin tangential springs with
// history, rotations, and Coulomb sliding, brought to mechanical equilibrium (force AND torque
// balance on every grain) after each small strain increment. docs/frictional.md has the scheme.
//
// One increment from a committed state (positions x, cell h, per-contact springs h_c) under the
// affine deformation F (x -> F x, h -> F h):
//   unknowns   the displacement of every grain and its rotation increment theta_i [rad];
//   per pair   n = d/|d| with d = x_i - x_j (nearest image; n from j to i), delta = R_i + R_j - |d|,
//              F_n = Hertz(delta), k_t = 8 G* a(delta) (contact/kernels.h);
//              du = d - d_0 (d_0: the pair's vector at the committed state, so du includes the
//              affine strain) and du_t = TangentialPart(du, n, R_i theta_i + R_j theta_j)
//              (contact/mindlin.h); the trial spring h = RotateIntoTangentPlane(h_c, n) - k_t du_t;
//              CoulombCap at mu F_n (return mapping: a sliding contact's spring is scaled to the cap);
//              force on i F_n n + h, on j the opposite; torques -R_i n x h on i, -R_j n x h on j;
//   solved by  L-BFGS (default; or FIRE 2.0, FrictionalOptions::method) on the 6N generalised
//              coordinates (x_i, R_i theta_i) with generalised forces (F_i, T_i / R_i), until max_i max(|F_i|, |T_i|/R_i) < force_tolerance <F_n>,
//              with k_t, mu F_n and the rotated spring of each contact frozen at the configuration
//              where the minimiser started (then the tangential force is the gradient of a potential, the
//              Huber function of du_t, and the minimiser converges; with the live cap mu F_n(delta)
//              the field is not conservative and FIRE orbits at residuals ~1e-4); at convergence the
//              live law is checked and, where it differs, frozen again (the outer fixed point of
//              the slip set, `refreezes`) until the live residual is below the tolerance too;
//              when that fixed point cycles (a rearrangement), the current configuration becomes
//              the increment's reference, springs set to their present forces (`rereferences`);
//   committed  h_c <- h (sticking and sliding contacts alike), new contacts (not in the history)
//              start from h_c = 0 with du measured from the committed positions, opened contacts
//              lose their spring; the rotation increments are added to State::rotation; the work
//              dissipated by sliding, sum over sliding contacts of mu F_n |du_t - du_t,elastic|,
//              is accumulated.
// This is LAMMPS's `mindlin/force` variant (the DEM's, dem.h): the spring is a force,
// incremented with the current k_t. The history of a state lives in State::contacts
// (tangential = h_c, the force on i for i < j; normal_force = F_n), written bit-exactly by the
// state file, so a DEM end state continues here and back.
//
// Units SI; Hertz law only (the harmonic law has no tangential stiffness); the cell any
// periodic cell (LAMMPS triclinic form).
#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"
#include "jampack/core/termination.h"
#include "jampack/contact/material.h"
#include "jampack/soft/energy.h"
#include "jampack/soft/minimizer.h"                // FireParameters

#include <cstdint>
#include <string>
#include <vector>

namespace jampack {

struct FrictionalOptions {
  // Grain material: G [Pa], nu, and the Coulomb coefficient mu = material.friction (>= 0; 0 gives
  // the frictionless forces, with rotations that carry no torque).
  Material material;
  // Equilibrium when max_i max(|F_i|, |T_i| / R_i) / <F_n> < force_tolerance (all grains).
  double force_tolerance = 1e-9;
  // Round-off: the effective tolerance is max(force_tolerance, roundoff_factor eps L <k_n> /
  // <F_n>), L the longest cell edge (the force precision that positions of magnitude L allow;
  // ~1e-11 at 1e6 Pa, ~1e-7 at 1 Pa for glass grains). 0: force_tolerance alone.
  double roundoff_factor = 10.0;
  // Unjammed: when no overlap exceeds this fraction of the pair's mean radius the increment is
  // converged whatever the relative residual (a gas below jamming, whose last overlaps close
  // only as a power law of the FIRE time). 1e-9 R <-> F_n ~ 1e-11 E* R^2.
  double unjammed_overlap = 1e-9;
  // Force evaluations (L-BFGS) or FIRE steps per increment before kIterationBudget. The stress-target protocols use at
  // most 1e5 of them, then undo the increment, retake it 4 times smaller and keep later increments below half its
  // size for a while.
  std::int64_t max_iterations = 200000;
  // Verlet skin [mean radii]; 0.05 (0.3 until session 22), as the frictionless minimiser's:
  // `generate --n 1000 --seed 2 --friction 0.3 --pressure 1e4` the same state, ~6 % faster.
  double verlet_skin = 0.05;
  // Re-reference a cycling increment: after this many refreezes in a row in which the live
  // residual did not fall below half its lowest value so far, the current configuration becomes
  // the reference of the rest of the increment (every spring set to its present, capped
  // tangential force; displacements and rotation increments from zero; no further strain), so
  // the history follows the rearrangement in pieces instead of the chord from the committed
  // state. 0: never (the whole increment one chord). docs/frictional.md, "Re-reference".
  int rereference_after = 3;
  // The minimiser of each frozen problem. kLbfgs (default): L-BFGS on the 6N generalised
  // coordinates with the force-based line search of the frictionless stage's own L-BFGS
  // (minimizer.h: a trial step alpha d is accepted when the trapezoid of the generalised force
  // along it, alpha (g0 + g1) / 2, is <= 1e-4 alpha g0; else it shrinks to the secant zero of
  // g within [0.1, 0.5]); the memory is kept across refreezes (the refrozen problem differs
  // little; clearing it cost 5x more evaluations, N = 200, mu = 0.3, 1e4 Pa: 1.04M against 215k).
  // kFire: FIRE 2.0 (the `fire` parameters). max_iterations counts force evaluations for both.
  enum class Method { kLbfgs, kFire };
  Method method = Method::kLbfgs;
  int lbfgs_memory = 10;          // stored (s, y) pairs
  double lbfgs_max_step = 0.1;    // largest generalised displacement of a grain per step [mean radii]
  // FIRE in reduced units: lengths in mean radii, forces in <k_n> mean radii (<k_n> the mean
  // normal stiffness of the increment's first evaluation), unit masses.
  FireParameters fire;
  // Wall-clock interval between Reporter::OnCheckpoint snapshots of the protocols
  // (FrictionalCompressToPhi, ...ToPressure, ...ToSigmaZz) [s]; 0 = none. A snapshot is taken
  // after the first increment committed once the interval has passed: the committed state
  // (positions, rotations, the contacts with their springs) plus, in meta["frictional_protocol"],
  // the protocol's target, step control, counters and last report. Neither this nor `resume`
  // changes a result.
  double checkpoint_seconds = 0.0;
  // Continue a protocol from such a snapshot, given as the state: the run ends in the same bits
  // (state and summary counts) as the uninterrupted one. Error if the state holds no protocol
  // snapshot, or one of another protocol, target or result-shaping option.
  bool resume = false;
  bool IsValid(std::string* why) const;
};

// The equilibrium report of a frictional state (physics.md §1; issue 14 item 6).
struct FrictionalReport {
  std::size_t contacts = 0;           // pairs with delta > 0
  std::size_t sliding = 0;            // of them at the Coulomb cap (|F_t| >= (1 - 1e-9) mu F_n)
  std::size_t rattlers = 0;           // grains with fewer than 2 contacts (the frictional rule)
  double z = 0.0;                     // 2 contacts / N
  double z_nonrattler = 0.0;          // 2 contacts among non-rattlers / non-rattlers
  double mean_normal_force = 0.0;     // <F_n> [N]
  double residual_force = 0.0;        // max_i |F_i| / <F_n>
  double residual_torque = 0.0;       // max_i |T_i| / (R_i <F_n>)
  double max_mobilisation = 0.0;      // max over contacts of |F_t| / (mu F_n) (0 when mu = 0)
  std::vector<std::size_t> mobilisation_histogram;  // 10 bins of |F_t| / (mu F_n) in [0, 1]
  double elastic_normal = 0.0;        // sum of the Hertz energies [J]
  double elastic_tangential = 0.0;    // sum of |h|^2 / (2 k_t) [J]
  Mat3 stress = Mat3::Zero();         // (1/V) sum f_i (x) d over contacts, normal + tangential [Pa]
  double pressure = 0.0;              // tr(stress) / 3 [Pa]
  double phi = 0.0;
};

struct FrictionalSummary {
  Termination termination = Termination::kConverged;
  std::string message;
  std::int64_t iterations = 0;        // evaluations (L-BFGS) or FIRE steps of the last increment (of all, in protocols)
  std::int64_t increments = 0;        // strain increments taken (protocols)
  std::int64_t refreezes = 0;         // outer fixed-point iterations beyond the first (see below)
  std::int64_t rereferences = 0;      // re-references of cycling increments (FrictionalOptions::rereference_after)
  std::int64_t retries = 0;           // stress targets: increments over budget, undone and retaken 4x smaller
  double dissipated = 0.0;            // work dissipated by sliding in these increments [J]
  FrictionalReport report;            // of the final state
  double seconds = 0.0;
  std::string BriefReport() const;
};

// The contact forces of a state from its stored history alone (no minimisation): the report.
// The history must name touching pairs of existing grains (else Error).
FrictionalReport FrictionalForces(const FrictionalOptions& options, const State& state);

// One touching pair of a frictional state, as the frictional stiffness matrix needs it
// (stiffness/frictional_stiffness.h): the live law at the committed configuration.
struct FrictionalContact {
  std::size_t i = 0, j = 0;           // i < j
  Vec3 branch = Vec3::Zero();         // d = x_i - x_j (image of j nearest to i) [m]; n = d / |d|
  double normal_force = 0.0;          // F_n [N]
  double normal_stiffness = 0.0;      // k_n = dF_n / d delta [N/m]
  double tangential_stiffness = 0.0;  // k_t = 8 G* a [N/m]
  Vec3 tangential = Vec3::Zero();     // F_t, the tangential force on i [N]
  bool sliding = false;               // |F_t| >= (1 - 1e-9) mu F_n, mu > 0 (the report's rule)
};
// The touching pairs of a state with its stored history (as FrictionalForces; Error as it).
std::vector<FrictionalContact> FrictionalContacts(const FrictionalOptions& options, const State& state);

// A prescribed motion of one increment, on top of the affine map: displacements [m] and rotation
// increments [rad] per grain (each empty or of size N). With equilibrate (default) it is only the
// starting point of the equilibration; without, it is the motion itself: the forces at it are
// committed with no minimisation (a kinematic step: loading paths in tests, driven grains).
struct FrictionalMotion {
  std::vector<Vec3> displacement;
  std::vector<Vec3> rotation;
  bool equilibrate = true;
};

// One increment: the affine deformation `deformation` (x -> F x, h -> F h; the identity for a
// plain re-equilibration), then equilibrium at fixed cell from the stored history, committed
// into `state` (positions, rotations, contacts) when the increment converges. On any other
// termination the state is left as it was. Error for invalid options or state.
FrictionalSummary FrictionalIncrement(const FrictionalOptions& options, const Mat3& deformation, State& state,
                                      Reporter* reporter = nullptr, const FrictionalMotion* motion = nullptr);

// The forces [N] and torques [N m] on every grain after the affine map `deformation` and the
// prescribed motion from the committed state, under the live law at fixed history; nothing is
// committed and nothing minimised (the finite-difference oracle of the stiffness matrix).
struct GrainForces {
  std::vector<Vec3> force, torque;
};
GrainForces FrictionalGrainForces(const FrictionalOptions& options, const State& state, const Mat3& deformation,
                                  const FrictionalMotion& motion);

// Quasi-static isotropic compression (or expansion) to packing fraction `target_phi` in equal
// increments no larger than max_step in phi, each one FrictionalIncrement.
FrictionalSummary FrictionalCompressToPhi(const FrictionalOptions& options, double target_phi, double max_step,
                                          State& state, Reporter* reporter = nullptr);

// Quasi-static isotropic compression to the pressure `target_pressure` [Pa] (stress with the
// tangential forces): increments of at most max_step in phi while p is below the target; an
// increment that passes the target by more than `pressure_tolerance` (relative) is undone and
// retaken smaller (secant in ln p against phi), so the committed path only ever moves towards
// the target. kFailure when the increments fall below 1e-12 in phi.
FrictionalSummary FrictionalCompressToPressure(const FrictionalOptions& options, double target_pressure,
                                               double pressure_tolerance, double max_step, State& state,
                                               Reporter* reporter = nullptr);

// The paper's uniaxial protocol quasi-statically: only the cell height Lz and the z coordinates
// are strained (F = diag(1, 1, s)) until sigma_zz (compressive positive, with the tangential
// forces) is `target_sigma_zz` [Pa] within `pressure_tolerance`; steps, overshoot and failure as
// FrictionalCompressToPressure, max_step in phi.
FrictionalSummary FrictionalCompressToSigmaZz(const FrictionalOptions& options, double target_sigma_zz,
                                              double pressure_tolerance, double max_step, State& state,
                                              Reporter* reporter = nullptr);

// The JSON forms of the frictional stage's equilibrium report (SI, keys with units) and of a
// protocol's summary (termination, counts, dissipated work, time, the report under
// "equilibrium").
nlohmann::json FrictionalReportJson(const FrictionalReport& r);
nlohmann::json FrictionalSummaryJson(const FrictionalSummary& s);

}  // namespace jampack
