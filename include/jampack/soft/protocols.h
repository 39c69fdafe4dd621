#pragma once
// Quasi-static compression protocols for frictionless soft spheres: affine steps (box and
// positions scaled together) each followed by an energy minimisation (minimizer.h).
//
//   CompressToPhi       affine isotropic steps from the current packing fraction to target_phi,
//                       above it (compression) or below it (decompression; below phi_c the
//                       packing unjams and ends with no contact, p = 0).
//   CompressToPressure  the packing fraction at which the minimised virial pressure p(phi) equals
//                       target_pressure (isotropic affine steps).
//   CompressUniaxial    the box height Lz at which the minimised virial sigma_zz equals
//                       target_sigma_zz, straining z only (Makse, Johnson & Schwartz's uniaxial
//                       protocol): Lz and every z coordinate are scaled by the same factor,
//                       z -> z Lz'/Lz (about the origin), Lx and Ly are never touched (bit for
//                       bit). The control variable is the compressive engineering strain
//                       eps_zz = 1 - Lz/Lz0, Lz0 the input height (eps_zz < 0: the box is
//                       stretched, when the input's sigma_zz is above the target). The full
//                       stress tensor is in the summary: the uniaxial strain raises sigma_zz
//                       more than sigma_xx, sigma_yy (an isotropic elastic solid has
//                       d sigma_xx / d sigma_zz = (K - 2G/3) / (K + 4G/3) < 1). Near jamming,
//                       where G/K -> 0, the difference is small (measured 2-7 % of the increase
//                       at p ~ 1e5 Pa, glass) and finite-N scatter of the input's stress
//                       (a few % at N ~ 1000) can hide it.
//
// CompressToPressure and CompressUniaxial share one root finder on a scalar control x that
// increases with compression (phi, resp. eps_zz) and a measured stress m (p, resp. sigma_zz,
// compressive positive). Bracket (steps of at most max_step, doubled or extrapolated), then the
// root of the linear model of y(x) = m^(1/(alpha-1)) (linear in x above jamming, m ~
// (x - x_J)^(alpha-1), alpha = 5/2 Hertz: y = m^(2/3)) through the two jammed points nearest
// the target (or one point and the affine slope), safeguarded by Illinois regula falsi and
// bisection. Each new point starts from the jammed upper (more compressed) end of the bracket
// when there is one (a small decompression stays in the basin; re-jamming from below near
// jamming is critically slow), else from the nearer end. A minimisation that stalls on a
// hypostatic network (still unjamming) counts as an m = 0 point. Both converge when
// |m - target| <= relative_tolerance * target; they end kFailure when the target lies outside
// phi in [0.05, 0.9] (last state returned) or m(x) jumps across it within round-off of x (a
// rearrangement; the closer end returned), kMinimizationBudget after max_minimizations.
//
// All end with State::contacts = the contact network with normal forces (ToContacts) and the
// figures of the final packing in the summary. Velocities, rotations and meta are not touched.
// Inputs are rejected (Error) when: options invalid (target phi not in (0, 0.9], pressure or
// sigma_zz <= 0 or not finite, strain step not in (0, 0.5), invalid law or minimiser options),
// state invalid, box not orthorhombic, or (Hertz) an input overlap delta/R > 0.1, where Hertz
// theory no longer applies. Overlaps beyond 0.1 reached BY the compression are reported
// (max_overlap, message), not an error.
#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"
#include "jampack/core/termination.h"
#include "jampack/soft/energy.h"
#include "jampack/soft/minimizer.h"

#include <cstdint>
#include <string>
#include <vector>

namespace jampack {

// Largest allowed input overlap delta / mean radius of the pair for the Hertz law.
constexpr double kMaxHertzOverlap = 0.1;
// Largest packing fraction a protocol may target or reach.
constexpr double kMaxProtocolPhi = 0.9;

// The protocols' default minimiser: our L-BFGS (kLbfgs). Measured: it converges the N = 10^4
// hypostatic hard-sphere start to 1e5 Pa in 2.2x less CPU than NLopt's L-BFGS (174 vs 385 s,
// loaded machine), and it keeps jammed packings in their basin better (docs/validation.md).
inline MinimizerOptions ProtocolMinimizerDefaults() {
  MinimizerOptions o;
  o.method = MinimizerOptions::Method::kLbfgs;
  return o;
}

struct CompressToPhiOptions {
  double target_phi = 0.0;  // required, in (0, 0.9]; above the current phi or below it (decompression)
  // Affine steps: `steps` equal steps in phi if > 0, else as many as needed so that no step
  // exceeds max_step (absolute change of phi).
  int steps = 0;
  double max_step = 1e-3;
  ContactLaw law;             // default: Hertz, the seed's glass
  MinimizerOptions minimizer = ProtocolMinimizerDefaults();  // used after every step
  // Hertz: an input overlap delta/R > 0.1 is an Error (false: allowed, still reported through
  // max_overlap). A sweep clears it after its first step: the overlap was then reached by its
  // own compression, which the protocols report rather than refuse.
  bool refuse_large_input_overlap = true;
  bool IsValid(std::string* why) const;
};

struct CompressToPressureOptions {
  double target_pressure = 0.0;      // [Pa], required, > 0
  double relative_tolerance = 1e-6;  // stop when |p - target| <= tol * target
  // Largest change of phi in one bracketing step (the first step is an estimate from the
  // Hertz/harmonic affine response, at most this; the next ones double or extrapolate).
  double max_step = 1e-3;
  int max_minimizations = 100;       // budget (one minimisation per phi tried)
  ContactLaw law;
  MinimizerOptions minimizer = ProtocolMinimizerDefaults();
  // Hertz: an input overlap delta/R > 0.1 is an Error (false: allowed, still reported through
  // max_overlap). A sweep clears it after its first step: the overlap was then reached by its
  // own compression, which the protocols report rather than refuse.
  bool refuse_large_input_overlap = true;
  // true (default): first ONE minimisation of the enthalpy U + p V over the positions and the
  // box size (MinimizerOptions::target_pressure), from the input scaled affinely to the
  // estimated phi of the target (at most max_step away); it ends at the target pressure
  // directly. Only if it does not converge does the bracketing in phi (below) continue from its
  // result. false: bracketing only, each point a minimisation at fixed box.
  bool relax_box = true;
  bool IsValid(std::string* why) const;
};

struct CompressUniaxialOptions {
  double target_sigma_zz = 0.0;      // [Pa], required, > 0 (compressive positive)
  double relative_tolerance = 1e-6;  // stop when |sigma_zz - target| <= tol * target
  // Largest change of the engineering strain eps_zz = 1 - Lz/Lz0 in one bracketing step (the
  // first step is an estimate from the Hertz/harmonic affine response, at most this). In (0, 0.5).
  double max_strain_step = 1e-3;
  int max_minimizations = 100;       // budget (one minimisation per Lz tried)
  ContactLaw law;
  MinimizerOptions minimizer = ProtocolMinimizerDefaults();
  // Hertz: an input overlap delta/R > 0.1 is an Error (false: allowed, still reported through
  // max_overlap). A sweep clears it after its first step: the overlap was then reached by its
  // own compression, which the protocols report rather than refuse.
  bool refuse_large_input_overlap = true;
  bool IsValid(std::string* why) const;
};

// Simple shear of the cell at fixed volume (ShearSimple): each of `steps` equal increments dg
// deforms the cell and the grains affinely by F = I + dg e_a e_b^T (plane "yz": y += dg z; "xz":
// x += dg z; "xy": x += dg y; the cell stays in LAMMPS's upper-triangular form, its tilt growing
// by dg times the cell's extent along b), then minimises the energy at fixed cell. The total
// engineering shear strain is `strain`. A tilt beyond half the corresponding edge is folded back
// by a lattice vector (LAMMPS's box flip: the same periodic system). The stress tensor after every
// step is in the summary's history (CompressionPoint::strain, ::stress); the virial stress is
// compressive positive, so a positive strain of an elastic packing gives a negative sigma_ab
// (tau_ab = -sigma_ab = G gamma).
struct SimpleShearOptions {
  std::string plane = "xz";  // "yz", "xz" or "xy"
  double strain = 1e-3;      // total engineering shear strain gamma, nonzero, |gamma| <= 1
  int steps = 1;             // increments, each followed by a minimisation at fixed cell, in [1, 10^6]
  ContactLaw law;
  MinimizerOptions minimizer = ProtocolMinimizerDefaults();  // relax_cell must be kIsotropic (fixed cell)
  bool refuse_large_input_overlap = true;
  bool IsValid(std::string* why) const;
};

// One minimised point of a protocol.
struct CompressionPoint {
  double strain = 0.0;     // ShearSimple: the shear strain gamma after this step (else 0)
  double phi = 0.0;
  double pressure = 0.0;   // [Pa]
  Mat3 stress = Mat3::Zero();  // virial stress tensor [Pa]
  double residual = 0.0;
  std::int64_t iterations = 0;
  Termination termination = Termination::kFailure;
};

struct CompressionSummary {
  Termination termination = Termination::kFailure;
  std::string message;
  double phi_initial = 0.0, phi = 0.0;
  double pressure = 0.0;          // virial pressure [Pa] (compressive positive)
  Mat3 stress = Mat3::Zero();     // virial stress tensor [Pa]
  double energy = 0.0;            // [J]
  std::size_t contacts = 0;
  double z_mean = 0.0;            // 2 N_contacts / N
  double z_nonrattler = 0.0;      // 2 N_c / N' (rattlers removed recursively, < 4 contacts)
  double rattler_fraction = 0.0;
  std::size_t nonrattlers = 0, contacts_nonrattler = 0;
  long isostatic_excess = 0;      // N_c - [3 (N' - 1) + 1]
  double residual = 0.0;          // of the last minimisation
  bool unjammed = false;
  bool roundoff_limited = false;  // some minimisation ended on the round-off floor
  // CompressToPressure: minimisations that stalled on a hypostatic network (a packing unjamming
  // critically slowly just below phi_J), counted as p = 0 points rather than failures.
  std::int64_t hypostatic_stalls = 0;
  double max_overlap = 0.0;       // delta / mean radius of the pair, final packing
  // CompressUniaxial: true, and the final compressive strain eps_zz = 1 - Lz/Lz0 (Lz0 the input
  // box height); BriefReport then also shows sigma_xx, sigma_yy, sigma_zz.
  bool uniaxial = false;
  double strain_zz = 0.0;
  // ShearSimple: the plane ("yz", "xz", "xy"; empty otherwise) and the total strain applied.
  std::string shear_plane;
  double shear_strain = 0.0;
  std::int64_t iterations = 0;    // minimiser iterations, all minimisations
  std::int64_t minimizations = 0;
  std::vector<CompressionPoint> history;
  double wall_seconds = 0.0;      // the whole protocol call
  double minimize_seconds = 0.0;  // of which inside Minimize (neighbour lists included)

  std::string BriefReport() const;
};

CompressionSummary CompressToPhi(const CompressToPhiOptions& options, State& state,
                                 Reporter* reporter = nullptr);
CompressionSummary CompressToPressure(const CompressToPressureOptions& options, State& state,
                                      Reporter* reporter = nullptr);
CompressionSummary CompressUniaxial(const CompressUniaxialOptions& options, State& state,
                                    Reporter* reporter = nullptr);
CompressionSummary ShearSimple(const SimpleShearOptions& options, State& state, Reporter* reporter = nullptr);

// Scales box and positions (about the origin) so that the packing fraction becomes phi.
void ScaleToPhi(Packing& packing, double phi);
// Sets the box height to lz [m] (> 0) and scales every z coordinate by lz / (old height), about
// the origin; the other box entries and coordinates are not touched. Orthorhombic boxes only.
void ScaleZTo(Packing& packing, double lz);

// The JSON form of a protocol's summary, as every soft-stage command prints it with --json
// (phi_initial (the input's) and phi, pressure and sigma [Pa], energy [J], contacts, Z, rattlers, isostatic excess, residual,
// counts, wall_seconds, termination, message; strain_zz for the uniaxial protocol).
nlohmann::json CompressionJson(const CompressionSummary& s);

// The "shear" block of a simple-shear run's JSON: plane, strain, and per step gamma, sigma (the
// stress tensor [Pa], compressive positive), pressure, residual_force, termination.
nlohmann::json ShearJson(const CompressionSummary& s, const SimpleShearOptions& so);

}  // namespace jampack
