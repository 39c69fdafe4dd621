#pragma once
// Energy minimisation of a frictionless soft-sphere packing at fixed box (or, with a target
// pressure, of the enthalpy with the box size a variable): FIRE 2.0, our own L-BFGS with a
// force-based line search (the protocols' default), or NLopt's L-BFGS, behind one interface
// (Ceres / OpenMM style: options in, summary out, positions updated in place).
//
// Convergence. With F_i the net force on particle i and <F_n> the mean normal force over the
// current contacts, the packing is converged when
//     residual = max_i |F_i| / <F_n> < force_tolerance,
// where the max runs over ALL particles (stricter than over non-rattlers only: a rattler with
// no contact has F_i = 0 exactly, one with 1-3 contacts is not in equilibrium unless those
// forces vanish). A packing with no contact left, or whose energy per particle falls below
// `unjammed_energy`, is converged and reported as unjammed (residual 0 when no contact is left,
// else that of the vanishing remnant, meaningless).
//
// Round-off floor. Positions are doubles of magnitude ~L (box length), so a contact overlap
// delta can only be set to ~eps*L; the net force then cannot be made smaller than about
// k_max*eps*L, i.e. residual_floor ~ eps * L * k_max / <F_n> (k = dF/d(delta)). For Hertz this is
// ~1.5 eps (L/delta): 1e-13 at delta/R ~ 1e-2 (N ~ 100), but ~1e-11 near jamming (delta/R ~ 5e-4)
// and ~1e-10 at p/E* ~ 1e-7 for N = 1000. The achieved residual at the floor is typically
// 0.3-1 times the estimate. A force_tolerance below the floor is unreachable, so with
// accept_roundoff_floor (default) the run ends kConverged with roundoff_limited = true (the
// message says so) as soon as the residual is below twice the floor estimate, or when it has
// stayed within roundoff_factor * floor for floor_patience iterations without a 10 % gain (the
// positions returned are then the ones of lowest residual inside the band: at the floor the
// residual wanders, up to 44 floors at N = 2000), or when it stalls (below) inside that band.
// A stall above the band (stall_iterations without a
// 10 % gain of the residual or a 1e-4 drop of the energy, FIRE's uphill limit, lbfgs_max_restarts NLopt runs without
// progress) is kFailure.
//
// Reduced units (internal; everything in the interface is SI). Length unit l = the power of two
// nearest to the mean radius (so scaling positions in and out is exact); force unit
// f0 = <k> l with <k> the mean contact stiffness dF/d(delta) of the input (or E* l^2 for
// Hertz, epsilon/l for the harmonic law when there is no contact); unit mass for every particle.
// The time unit is then 1/omega of a typical contact, so FIRE's time steps are O(0.1-1)
// whatever the material and pressure. Energies and forces are converted back to J and N.
//
// Every method evaluates the lean force loop of force_field.h (grains in a spatial order,
// structure-of-arrays, one pass for energy, forces and the convergence figures), on `threads`
// threads (bit-identical results for any count; the rest of an iteration stays serial).
//
// L-BFGS (kLbfgs, ours): two-loop recursion with `lbfgs_memory` pairs, the initial inverse
// Hessian gamma P^-1 with P the diagonal preconditioner (each grain's summed contact stiffness
// sum_c k_c, floored at 1e-3 of the mean; lbfgs_precondition) or the identity, and a line
// search on the directional derivative only: the energy change of a trial step alpha d is taken
// as the trapezoid of the force along it, dE = alpha (g0 + g1) / 2 with g = -F.d (exact to
// O(alpha^3), and never round-off limited like the energy itself, which near jamming changes by
// less than its own rounding per step). A trial is accepted when dE <= c1 alpha g0 (c1 = 1e-4),
// else the step shrinks to the secant zero of g, within [0.1, 0.5] of the trial. Steps are
// capped per grain at lbfgs_max_step and at lbfgs_max_step_overlaps mean contact overlaps (a
// jammed packing's basin is about an overlap wide: a long step along a soft direction can
// leave it; the cap grows while no progress is made, see the option). A pair is stored only when s.y > 0.
//
// NLopt (kNlopt): NLopt's LD_LBFGS with scaled variables, and once its energy line search is
// round-off limited the energy replaced by the force path integral; see the notes at the top of
// minimizer.cpp. NLopt exceptions and result codes never escape: they become a Termination.
//
// Termination mapping: kConverged (converged, unjammed, or round-off limited: see the flags),
// kIterationBudget (max_iterations reached), kWallBudget, kUserStopped
// (Reporter returned false), kFailure (stalled above the floor, non-finite energy).
#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"
#include "jampack/core/termination.h"
#include "jampack/soft/energy.h"

#include <cstdint>
#include <string>
#include <vector>

namespace jampack {

class MinimizationCache;  // minimization_cache.h

// FIRE 2.0 (Guenole et al., Comput. Mater. Sci. 173, 109584 (2020)), semi-implicit Euler, with
// the "initial delay" and the half step back on P = F.v <= 0. Times in reduced units (above).
struct FireParameters {
  double dt_start = 0.1;     // initial time step (the paper's dt_MD)
  // 3 dt_start: about the semi-implicit Euler stability limit 2/omega_max, omega_max^2 <~
  // 2 sum_contacts k ~ 30 <k> for 6-8 contacts. (The paper's 10 dt_MD, i.e. 1.0 here, keeps
  // FIRE restarting forever near jamming: measured 10^5+ steps instead of ~10^3.)
  double dt_max = 0.3;
  double dt_min = 0.002;     // 0.02 dt_MD (paper)
  int n_delay = 20;          // steps with P > 0 before dt may grow / alpha shrink (paper: 20)
  double f_inc = 1.1;        // dt growth factor (paper)
  double f_dec = 0.5;        // dt shrink factor on P <= 0 (paper)
  double alpha_start = 0.25; // mixing parameter after a restart (FIRE 2.0: 0.25; FIRE 1: 0.1)
  double f_alpha = 0.99;     // alpha shrink factor (paper)
  int max_uphill = 2000;     // consecutive P <= 0 steps before giving up (paper N_P<0,max)
  bool initial_delay = true; // no dt shrink / alpha reset during the first n_delay steps
  bool half_step_back = true;  // x <- x - dx/2 on P <= 0 (the FIRE 2.0 inertia correction)
  double max_displacement = 0.1;  // cap on any particle's step [reduced length] (LAMMPS dmax)
};

struct MinimizerOptions {
  enum class Method { kFire, kLbfgs, kNlopt };
  Method method = Method::kFire;
  // Converged when max_i |F_i| / <F_n> < force_tolerance (see above).
  double force_tolerance = 1e-12;
  // Budget: FIRE steps, or L-BFGS energy+gradient evaluations (both L-BFGS count the same way).
  std::int64_t max_iterations = 2000000;
  double max_wall_seconds = 0.0;  // 0 = unlimited
  // Unjammed when the energy per particle < unjammed_energy, in units of the law's own energy
  // scale: E* l^3 (Hertz; 1e-25 <-> delta/R ~ 1e-10) or epsilon (harmonic).
  double unjammed_energy = 1e-25;
  // Stall: this many iterations (FIRE steps / L-BFGS evaluations) without the best residual
  // improving by 10 % or the energy falling by 1e-4 of itself.
  std::int64_t stall_iterations = 20000;
  bool accept_roundoff_floor = true;
  double roundoff_factor = 10.0;     // width of the floor band (above)
  std::int64_t floor_patience = 1000;  // iterations without a 10 % gain inside the band
  // Verlet skin [reduced length, i.e. ~mean radii]; the list is rebuilt when a particle has
  // moved more than skin/2 (VerletList::Update before every evaluation). This is the smallest
  // and first skin: the force field widens it up to 8 times while its lists last fewer than 30
  // evaluations, and narrows it back when they last 240 (soft/force_field.h; no result changes,
  // only the time: N = 10^4 at phi 0.665, L-BFGS 6.2 -> 4.9 s, FIRE 7.0 -> 6.4 s). 0.05 (0.3 until
  // session 22): a jammed packing moves little between rebuilds, and the thinner shell has ~1/3
  // fewer pairs to test: the main job (N = 1000 to phi_c) 10.35 -> 9.82 s, `generate --n 5000
  // --phi 0.66` soft stage 39.1 -> 37.7 s, the same iterations and bits (bench/ at phi 0.655: no change).
  double verlet_skin = 0.05;
  int threads = 1;  // threads of the force loop, in [1, 256] (results do not depend on it)
  // Target pressure [Pa]. 0 (default): the box is fixed. > 0: the box is a variable too, scaled
  // isotropically about the origin (like the protocols' affine steps; the variable is
  // sqrt(N) mean radii times ln(L/L_input)), and the minimiser looks for a minimum of the
  // enthalpy U + p V: force balance at a virial pressure equal to the target. Converged when the
  // force residual is converged (as above) and |p / target_pressure - 1| < pressure_tolerance.
  // Never "unjammed" (the box shrinks until the grains carry the pressure). Orthorhombic boxes.
  double target_pressure = 0.0;
  double pressure_tolerance = 1e-6;  // relative, with target_pressure; in (0, 1)
  // With target_pressure: how the cell may deform. kIsotropic (default): one scale, as above.
  // kAll: all six strains of the cell are variables (h = F h_input with F upper triangular, the
  // cell stays in LAMMPS's triclinic form; the variables are sqrt(N) ln F_aa and sqrt(N) F_ab),
  // i.e. the enthalpy U + p V is minimised over positions and cell shape: the stationary point
  // has force balance and the stress tensor W / V = p I, shear stresses zero (the
  // shear-stabilised packings of Dagois-Bohy et al., PRL 109, 095703 (2012)). Converged when
  // every component of W / V - p I is below pressure_tolerance * p (and the forces as above).
  // kShape (no target pressure): the energy at fixed volume with the five shape strains free
  // (F_22 = 1 / (F_00 F_11)); converged when the deviatoric stress is below pressure_tolerance
  // times the pressure; the packing may unjam as at fixed cell. kIsotropic without a target
  // pressure: the cell is fixed.
  enum class CellRelax { kIsotropic, kShape, kAll };
  CellRelax relax_cell = CellRelax::kIsotropic;
  // With target_pressure: the box never shrinks beyond this packing fraction (nor below twice
  // the neighbour search radius); there the step is refused, so an impossible target ends as a
  // failure at the bound. In (0, 0.95] (limits::kMaxStatePhi).
  double max_phi = 0.95;
  FireParameters fire;
  int lbfgs_memory = 10;          // L-BFGS stored pairs (ours and NLopt's vector storage)
  // ours: diagonal (summed contact stiffness) preconditioner. Off by default: measured on
  // N = 1000 Hertz packings near jamming it needs more evaluations (13.8k vs 9.7k, and 4x the
  // rejected line-search trials): the diagonal misses the strong coupling of the contacts.
  bool lbfgs_precondition = false;
  double lbfgs_max_step = 0.1;    // ours: largest displacement of a grain in one step [reduced length]
  // ours: also at most this many mean contact overlaps per step (0 = no such cap), doubled (up
  // to 64x) after every 1000 evaluations without progress and reset with progress. Measured:
  // without it (or at 20 or more) a decompressed jammed packing (N = 100) leaves its basin and
  // unjams, and 3 of 8 sweeps of N = 1000 (at 10) collapse under compression; a fixed cap of 2
  // makes a hypostatic N = 10^4 start or a packing unjamming near phi_c crawl (stall).
  double lbfgs_max_step_overlaps = 2.0;
  int lbfgs_max_restarts = 30;    // NLopt restarts from the best point without 10 % progress;
                                  // ours: line-search failures in a row before giving up
  // Record the energy [J] at every accepted FIRE step (P > 0) in MinimizerSummary::energy_history.
  bool record_energies = false;
  std::int64_t report_every = 1000;  // Reporter call every this many iterations
  // Finished minimisations to reuse and to add to (minimization_cache.h); not owned, not part
  // of the result (nullptr: none).
  MinimizationCache* cache = nullptr;

  bool IsValid(std::string* why) const;
};
const char* MethodName(MinimizerOptions::Method m);
// The cell strains a minimisation with these options relaxes, as the isostatic count takes them
// (ContactNetworkOptions::cell_strains): 0 for a fixed or isotropically scaled cell, else
// kCellShapeStrains.
int RelaxedCellStrains(const MinimizerOptions& o);

struct MinimizerSummary {
  Termination termination = Termination::kFailure;
  std::string message;
  MinimizerOptions::Method method = MinimizerOptions::Method::kFire;
  std::int64_t iterations = 0;      // FIRE steps / L-BFGS evaluations
  std::int64_t evaluations = 0;     // energy + force evaluations
  std::int64_t neighbor_builds = 0; // Verlet list (re)builds
  std::int64_t restarts = 0;        // FIRE: P <= 0 events; L-BFGS: memory resets (ours), NLopt runs after the first
  std::int64_t rejected_steps = 0;  // ours: line-search trials refused (each one an evaluation)
  double initial_energy = 0.0;      // [J]
  double energy = 0.0;              // [J], at the returned positions
  double residual = 0.0;            // max_i |F_i| / <F_n> (0 without contacts)
  double max_force = 0.0;           // max_i |F_i| [N]
  double mean_contact_force = 0.0;  // <F_n> [N]
  double roundoff_floor = 0.0;      // floor estimate eps * L * k_max / <F_n> at the end
  double pressure = 0.0;            // virial pressure [Pa]
  Mat3 stress = Mat3::Zero();       // virial stress tensor [Pa] (energy.h), returned positions
  double max_overlap = 0.0;         // max delta / mean radius of the pair
  double box_scale = 1.0;           // returned box lengths / input box lengths (target_pressure)
  std::size_t contacts = 0;
  bool unjammed = false;
  bool roundoff_limited = false;
  bool stalled = false;             // kFailure because progress stopped above the floor band
  // FIRE: energies at accepted steps (P > 0 after the step) must not increase. Counted always;
  // increase relative to |E| of the previous accepted step.
  std::int64_t accepted_steps = 0;
  std::int64_t energy_increases = 0;
  double max_energy_increase = 0.0;
  std::vector<double> energy_history;  // [J], only with record_energies
  std::string nlopt_result;            // L-BFGS: last NLopt outcome (code or exception)
  double wall_seconds = 0.0;

  std::string BriefReport() const;
};

// Minimises the elastic energy over the particle positions at fixed box and radii (or the
// enthalpy over positions and box size, with target_pressure). On return packing.position (and
// packing.box) hold the returned configuration (the converged one, or the best seen).
// Throws Error for invalid options, law or packing (non-orthorhombic box, box too small for the
// neighbour search, ...). NLopt failures become a Termination, never an NLopt exception.
MinimizerSummary Minimize(const MinimizerOptions& options, const ContactLaw& law, Packing& packing,
                          Reporter* reporter = nullptr);

}  // namespace jampack
