#pragma once
// One jamming verdict for a state, with the same words in every command that writes or reads a
// state (generate, compress, sweep, dem, import-lammps, info).
//
// Two kinds of state:
//  - SOFT (some pair overlaps by more than gap_tolerance (R_i + R_j)): the force-bearing contacts
//    under the contact law (delta > 0), rattlers removed recursively (fewer than 4 contacts),
//    the isostatic excess N_c - [3 (N' - 1) + 1] of the non-rattlers (periodic, frictionless),
//    and the force balance max_i |F_i| / <F_n>. JAMMED when the backbone is non-empty, in
//    force balance (below force_balance_tolerance, or within roundoff_factor round-off floors)
//    and not hypostatic (excess >= 0).
//  - HARD SPHERES (no overlap beyond gap_tolerance): contacts are the pairs within the gap
//    tolerance, as in the Lubachevsky-Stillinger engine; JAMMED when that network has a
//    backbone and is not hypostatic. Forces are not defined; the reduced pressure is quoted
//    when known (options).
// Excess 0, 1 or 2 is "isostatic" (a periodic packing has up to two contacts beyond the count
// at the jamming point), more is "hyperstatic".
//
// Stability (test_stability, soft states that pass the tests above): the stiffness matrix of
// moduli.h (rattlers removed, one grain pinned). Its Hessian must be positive definite (no zero
// mode beyond the global translations: else floppy, NOT JAMMED; a negative eigenvalue: not an
// energy minimum, NOT JAMMED), and the relaxed elastic tensor C decides stability against
// shear of the cell: "shear-stable" when its smallest eigenvalue (Mandel form) is positive
// (above moduli's rigidity tolerance), else "unstable to shear (S)" with S the strain
// component that dominates the softest eigenvector (yz, xz, xy, or a pure shear such as
// xx-yy). A small periodic packing at fixed cell shape is often unstable to some shear
// (Dagois-Bohy et al., PRL 109, 095703 (2012)). Without the test the line ends "shear
// stability not tested".
//
// Lines (examples):
//   JAMMED, shear-stable: isostatic (excess 0), Z' = 5.9959, rattlers 2.00 %, force balance 1.5e-07
//   JAMMED, unstable to shear (xz): isostatic (excess 1), ..., force balance 4.2e-08; relaxed C eigenvalue -3.1 Pa
//   NOT JAMMED: floppy (the Hessian has a zero mode beyond the translations), excess 0, Z' = ...
//   NOT JAMMED: contact network hypostatic (excess -119: at least 118 floppy modes at fixed cell), Z' = 5.741, ...
// (Maxwell: 3 (N' - 1) - N_c zero modes at least, at fixed cell; the isostatic count's +1 is the
// pressure's degree of freedom.)
//   NOT JAMMED: not in force balance (largest net force 3.2e-02 of the mean contact force), Z' = 6.10
//   NOT JAMMED: no rigid backbone (12 contacts, every grain a rattler)
// Hard spheres add "hard spheres at reduced pressure 1e+12" after the first word.
#include "jampack/core/packing.h"
#include "jampack/soft/energy.h"

#include <cstddef>
#include <limits>
#include <string>

namespace jampack {

struct JammingVerdictOptions {
  // Largest max_i |F_i| / <F_n> of a soft state in force balance [-]. Default 1e-6: minimised
  // packings reach 1e-12 far above phi_c and ~1e-7 within 1e-6 of it (the round-off floor
  // grows as the overlaps shrink).
  double force_balance_tolerance = 1e-6;
  // A residual within this many round-off floors also counts as balanced [-]. The floor
  // estimate is eps L k_max / <F_n> (soft/minimizer.h: positions of magnitude L set the overlaps
  // to ~eps L only), ~5e-8 within 1e-6 of phi_c at N = 1000; what the minimiser actually reaches
  // there and reports as "converged to the round-off floor" was measured at up to 72 times the
  // estimate (jamming point of N = 1000, seed 4: residual 3.96e-6, estimate 5.5e-8).
  double roundoff_factor = 100.0;
  // Hard spheres touch when their gap is below gap_tolerance (R_i + R_j); overlaps larger than
  // this make the state soft [-]. Default 1e-9 (the Lubachevsky-Stillinger engine's).
  double gap_tolerance = 1e-9;
  // Reduced pressure PV/NkT of a hard-sphere state, quoted in its line when finite [-].
  double hard_sphere_reduced_pressure = std::numeric_limits<double>::quiet_NaN();
  // Test the stiffness matrix (zero modes, shear stability; ComputeModuli, ~0.1 s at N = 10^3,
  // ~2 s at 10^4 with OpenBLAS, minutes and GB at 10^5).
  bool test_stability = true;
  // Strains of the cell that were relaxed with the positions (soft/minimizer.h relax_cell): 0
  // (fixed cell) or kCellShapeStrains = 5 (the shape at fixed volume, or all six strains at a
  // prescribed pressure; analysis/contacts.h).
  // The isostatic count adds them: N_c - [3 (N' - 1) + 1 + cell_strains], the contacts a
  // network needs to be rigid against the translations and the cell's shape changes (the
  // counting of Dagois-Bohy et al., PRL 109, 095703 (2012)).
  int cell_strains = 0;
  bool IsValid(std::string* why) const;
};

struct JammingVerdict {
  bool jammed = false;
  bool soft = false;                  // overlapping contacts (else hard spheres)
  std::size_t contacts = 0;           // all contacts (soft: delta > 0; hard: gap < tolerance)
  std::size_t n_rattlers = 0;
  std::size_t n_nonrattlers = 0;      // N'
  std::size_t contacts_nonrattler = 0;  // N_c
  long isostatic_excess = 0;          // N_c - [3 (N' - 1) + 1 + cell_strains] (0 without a backbone)
  double z_nonrattler = 0.0;          // 2 N_c / N'
  double rattler_fraction = 0.0;
  double residual = std::numeric_limits<double>::quiet_NaN();  // soft: max_i |F_i| / <F_n> [-]
  double roundoff_floor = std::numeric_limits<double>::quiet_NaN();  // soft: eps L k_max / <F_n> [-]
  // Stability (test_stability and a soft state that passed the other tests)
  bool stability_tested = false;
  bool hessian_positive_definite = false;  // no zero mode beyond the translations
  long zero_modes = -1;               // counted by LowestModes when not positive definite (-1: not counted)
  bool shear_stable = false;          // relaxed C positive definite (Mandel form)
  double c_min_eigenvalue = 0.0, c_max_eigenvalue = 0.0;  // of the relaxed C, Mandel form [Pa]
  std::string unstable_strain;        // dominant strain of the softest mode of C when not shear-stable
  std::string line;                   // the one-line verdict
};

// The verdict of a packing under a contact law (used for soft states). Orthorhombic boxes only;
// Error for another box, an invalid packing, law or options. `moduli`: the ModuliSummary of
// the same packing under the same law with the default ModuliOptions (but require_equilibrium),
// when the caller has it: the stability test then takes it instead of factorising the Hessian
// again (the `moduli` command: one factorisation fewer).
struct ModuliSummary;
struct ModuliOptions;
// The ModuliOptions the stability test computes with (the defaults under `law`, balance checked
// by the verdict itself): a caller's moduli can stand in when SameModuliResult with these.
ModuliOptions VerdictModuliOptions(const ContactLaw& law);
JammingVerdict AssessJamming(const Packing& packing, const ContactLaw& law,
                             const JammingVerdictOptions& options = {}, const ModuliSummary* moduli = nullptr);

// The verdict of a frictional state (HasTangentialForces, analysis/contact_forces.h): the
// contacts of StateContactForces with their stored tangential forces; rattlers have fewer than
// 2 contacts (recursively); residual = the larger of max_i |F_i| / <F_n> and max_i |T_i| /
// (R_i <F_n>); isostatic_excess = N_c - (2 N' - 1) (3 constraints per contact against the 6 N'
// - 3 degrees of freedom of the non-rattlers, Z_iso = 4). Jammed = in force and torque balance
// (residual <= options.force_balance_tolerance) with a positive pressure (normal + tangential)
// and a non-rattler backbone. Stability needs the frictional stiffness matrix
// (stiffness/frictional_stiffness.h): without `moduli` it is not tested (stability_tested =
// false and the line says so); with the moduli of the same state (ComputeFrictionalModuli), the
// verdict takes their stability test (hessian_positive_definite: the symmetric part of K
// positive definite), rigidity (shear_stable: relaxed C positive definite) and C's eigenvalues.
// `mu` (the Coulomb coefficient, NaN if unknown) is only quoted. Error as AssessJamming.
JammingVerdict AssessFrictionalState(const State& state, const ContactLaw& law, double mu,
                                     const JammingVerdictOptions& options = {}, const ModuliSummary* moduli = nullptr);

// The one verdict of a state a command wrote or read, as every command gives it: AssessJamming
// with the stiffness-matrix test (zero modes, shear stability) up to kStabilityTestMaxN grains
// (it costs ~2 s at N = 10^4 and minutes and GB at 10^5; `moduli` runs it beyond).
// cell_strains: JammingVerdictOptions::cell_strains; moduli: as AssessJamming's.
inline constexpr std::size_t kStabilityTestMaxN = 20000;
JammingVerdict StateVerdict(const Packing& packing, const ContactLaw& law,
                            double hard_sphere_reduced_pressure = std::numeric_limits<double>::quiet_NaN(),
                            int cell_strains = 0, const ModuliSummary* moduli = nullptr);
// The JSON form of a verdict, for --json and state headers: {"line", "jammed", "soft",
// "contacts", "isostatic_excess", "z_nonrattler", "rattler_fraction", "residual_force",
// "roundoff_floor", "stability_tested", "hessian_positive_definite", "shear_stable",
// "c_min_eigenvalue_pa", "unstable_strain"}.
nlohmann::json VerdictJson(const JammingVerdict& v);
// Sets the top-level "verdict" (the line) and "jammed" of a JSON summary and "final_state"
// (VerdictJson).
void AddVerdict(nlohmann::json& summary, const JammingVerdict& v);

}  // namespace jampack
