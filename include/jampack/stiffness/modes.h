#pragma once
// A jamming certificate from the lowest eigenvalues of the stiffness (Hessian) matrix.
//
// A packing is jammed (rigid and stable at fixed box) when its Hessian, restricted to the
// non-rattlers, has no zero or negative eigenvalue beyond the three rigid translations of a
// periodic cell. LowestModes computes the k lowest eigenvalues of that Hessian and counts the
// zero modes among them.
//
// Two matrices, two physical meanings:
//  - LowestModes (contact law): H = d^2U/dx dx of the soft packing, as in hessian.h: per
//    force-bearing contact k n n^T - (F/r)(I - n n^T), the pre-stress term included. Eigenvalues
//    are the squared vibration frequencies times the mass (unit masses), [N/m]. A zero mode is a
//    floppy mode of the energy landscape, a negative one a saddle (not an energy minimum).
//  - LowestModesUnitSprings (bare contact network): H = sum over contacts of n n^T (unit springs,
//    1 N/m, no pre-stress) on the geometric contacts of FindContacts (analysis/contacts.h: pairs
//    within a relative gap tolerance), so that a hard-sphere packing can be certified too. Its
//    null space is the space of first-order floppy motions of the contact network (the kernel
//    of the rigidity/compatibility matrix): zero modes = 3N' - 3 - rank(H), and Maxwell counting
//    gives zero modes >= 3(N' - 1) - N_c = -(isostatic excess) - 1 (contacts.h counts the excess
//    against 3(N' - 1) + 1, the +1 being the pressure's degree of freedom; every state of
//    self-stress, e.g. the contact forces of a packing in force balance, adds one zero mode more).
//    Zero unit-spring modes beyond the translations: not rigid to first order. None: rigid.
//
// Rattlers: removed recursively with the rule of hessian.h / moduli.h (fewer than min_contacts
// contacts among the others, default 4 = d + 1), rows, columns and contacts touching one left
// out; each would otherwise add 3 trivial zero modes. min_contacts = 0 keeps every particle (then
// an isolated rattler shows up as 3 zero modes).
//
// Translations: NOT removed by pinning a particle (as moduli.h does for its solve): pinning is a
// constraint that changes the spectrum. Instead the shift-invert operator is projected on the
// complement of the three rigid translations t_a of the kept particles,
//     y = P (H - sigma I)^-1 P x,   P = I - sum_a t_a t_a^T / N',
// which commutes with H (H t_a = 0 exactly: every contact adds +K and -K). The translations then
// have nu = 0 (lambda = infinity) and are never among the lowest: the k eigenvalues returned are
// the k lowest of H beyond the translations, and zero_modes counts zero modes beyond them.
//
// Method: Spectra 1.0 (SymEigsShiftSolver, implicitly restarted Lanczos with full
// reorthogonalisation) on nu = 1/(lambda - sigma), with (H - sigma I) factorised once by CHOLMOD
// (SparseCholesky) and one solve per Lanczos step. sigma = -zero_tolerance * mean diagonal of H
// (see the option). If H has an eigenvalue below sigma the factorisation fails: sigma is moved
// down by 100x at a time (at most to -(mean diagonal)) and the negative eigenvalues are counted
// (negative_modes: not an energy minimum). Degenerate eigenvalues (a crystal, a floppy network's
// null space) are found because the Krylov basis is larger than k (krylov_dimension) and
// round-off seeds every direction; the zero-mode count of a network with more than k zero modes
// is only a lower bound (zero_modes_lower_bound).
//
// One factorisation for moduli and modes: given the moduli's CHOLMOD factor of the same matrix
// with one particle pinned (PinnedFactor, sparse_cholesky.h; checked entry for entry), the
// operator is P H^+ P from it, i.e. shift-invert at sigma = 0, and nothing is factorised. Those
// eigenvalues are kept only when Lanczos converged and all of them lie above 10 zero thresholds;
// a zero or near-zero mode sends the computation to the shifted factorisation above
// (factor_reused says which). `jampack moduli` at N = 10^4: 4.5 s -> 3.0 s.
//
// Units: SI; eigenvalues and the mean diagonal in N/m (unit springs: 1 N/m per contact).
#include "jampack/analysis/contacts.h"
#include "jampack/core/packing.h"
#include "jampack/core/termination.h"
#include "jampack/soft/energy.h"
#include "jampack/stiffness/sparse_cholesky.h"

#include <cstddef>
#include <string>
#include <vector>

namespace jampack {

struct LowestModesOptions {
  int k = 20;  // number of lowest eigenvalues (beyond the 3 translations), >= 1
  // A mode is zero when |lambda| <= zero_tolerance * (mean diagonal entry of H), in (0, 1).
  // Default 1e-8: round-off leaves a true zero mode at ~1e-15 of the mean diagonal, while the
  // softest mode of a jammed packing sits at ~(Delta Z)^2 or ~1/L^2 of it (>= 1e-6 for the
  // packings of this code). Also sets the shift: sigma = -zero_tolerance * mean diagonal.
  double zero_tolerance = 1e-8;
  int min_contacts = 4;          // rattler rule (recursive; 4 = d + 1); 0 keeps all particles
  // Spectra's convergence: a Ritz value nu is accepted when its residual is below
  // tolerance * |nu|; the eigenvalue error is of order tolerance^2 (symmetric problem). In (0, 1).
  double tolerance = 1e-12;
  int max_restarts = 1000;       // Spectra's maxit (implicit restarts), >= 1
  // Lanczos basis size (Spectra's ncv); 0 = max(2k + 1, k + 20), clamped to the matrix size.
  // Must exceed k when given.
  int krylov_dimension = 0;
  bool IsValid(std::string* why) const;
};

struct LowestModesSummary {
  Termination termination = Termination::kFailure;  // kConverged: all k (or all there are) converged
  std::string message;               // one line: what was computed, the verdict, warnings
  std::string network;               // "contact law (hertz)", "unit springs", ...
  // Network
  std::size_t n = 0, n_rattlers = 0, n_nonrattlers = 0;
  std::size_t contacts = 0;          // contacts given
  std::size_t contacts_nonrattler = 0;  // N_c
  std::string rattlers;              // how rattlers were treated (one phrase)
  std::size_t dofs = 0;              // 3 N' (translations projected out, not pinned)
  // Spectrum
  double mean_diagonal = 0.0;        // mean diagonal entry of H [N/m]
  double sigma = 0.0;                // shift of the factorised matrix H - sigma I [N/m], < 0
  double zero_threshold = 0.0;       // zero_tolerance * mean_diagonal [N/m]
  std::vector<double> eigenvalues;   // the lowest, ascending [N/m] (min(k, dofs - 3) of them)
  std::size_t zero_modes = 0;        // |lambda| <= zero_threshold, beyond the 3 translations
  bool zero_modes_lower_bound = false;  // every computed eigenvalue was zero: there may be more
  std::size_t negative_modes = 0;    // lambda < -zero_threshold among those computed (not a minimum)
  bool jammed = false;               // converged, no zero and no negative mode, N' > 0
  std::size_t free_spins = 0;        // frictional: free spins pinned beforehand, not among the zero modes
  // Solver
  CholeskyInfo factor;               // CHOLMOD figures of H - sigma I (or of the reused factor)
  bool factor_reused = false;        // the moduli's factor of H with a grain pinned; sigma = 0
  long iterations = 0;               // Spectra restarts
  long operations = 0;               // solves (matrix operations)
  double assembly_seconds = 0.0, factor_seconds = 0.0, eigen_seconds = 0.0, wall_seconds = 0.0;

  std::string BriefReport() const;
};

// The k lowest eigenvalues of the Hessian of `packing` under `law` (force-bearing contacts from
// ForceContacts, any cell; Error for invalid options, packing or law).
// Force balance is not checked (the Hessian is defined anywhere; moduli.h needs balance).
LowestModesSummary LowestModes(const LowestModesOptions& options, const Packing& packing, const ContactLaw& law);

// The same for the bare contact network with unit springs, H = sum n n^T (1 N/m, no pre-stress),
// on FindContacts(packing, network) (pairs with gap < gap_tolerance (R_i + R_j); orthorhombic
// box). network.min_contacts is ignored: options.min_contacts is the rattler rule.
LowestModesSummary LowestModesUnitSprings(const LowestModesOptions& options, const Packing& packing,
                                          const ContactNetworkOptions& network = {});

// The core: the Hessian of a contact list of n particles (hessian.h: PairStiffnessBlock of each
// contact's force and stiffness; force 0 and stiffness 1 N/m give unit springs). `network` only
// labels the summary.
// With `reuse` (ComputeModuliFromContacts' factor of the same contacts, moduli.h): when its
// matrix is this Hessian with the pinned grain's rows and columns removed, entry for entry,
// the shift-invert operator is P H^+ P from that factor (sigma = 0, factor_reused) and no
// factorisation is made; otherwise it is ignored.
LowestModesSummary LowestModesFromContacts(const LowestModesOptions& options, const std::vector<PairContact>& contacts,
                                           std::size_t n, const std::string& network = "contact list",
                                           const PinnedFactor* reuse = nullptr);

// The vibrational density of states D(omega) of a soft packing: ALL eigenvalues of the mass-
// weighted Hessian M^-1/2 H M^-1/2 (H as LowestModes: pre-stress included, rattlers removed
// recursively), by Eigen's dense SelfAdjointEigenSolver, so at most max_dofs = 3 N' (N' <= 2000
// by default; O(dofs^3): ~2 s at N' = 1000, ~1 min at 2000). Masses m_i = density (4/3) pi R_i^3.
// omega_k = sqrt(lambda_k) [rad/s] for the 3 N' - 3 modes beyond the translations (the three
// smallest |lambda|, zero to round-off, are dropped); a negative lambda (not a minimum) gives a
// negative omega = -sqrt(-lambda), counted in negative_modes. D is a histogram on `bins` equal
// bins in [0, omega_max], normalised so that sum D d_omega = 1 [s/rad].
// omega_star: the lowest frequency at which D reaches half of its maximum (linear interpolation
// between bin centres): the characteristic frequency of the excess of low-frequency modes that
// Silbert, Liu & Nagel (PRL 95, 098301 (2005)) find to scale as omega* ~ Delta z near jamming.
struct SpectrumOptions {
  double density = 2500.0;      // grain material density [kg/m^3] (glass)
  int min_contacts = 4;         // rattler rule, as LowestModesOptions
  std::size_t max_dofs = 6000;  // largest 3 N' for the dense solver
  int bins = 100;               // histogram bins, in [4, 10^5] (50 flattens omega* near phi_c at N = 1000)
  bool IsValid(std::string* why) const;
};

struct VibrationalSpectrum {
  std::size_t n_nonrattlers = 0, dofs = 0;
  double z_nonrattler = 0.0;     // 2 N_c / N' of the network the spectrum is of
  std::vector<double> omega;     // ascending [rad/s], 3 N' - 3 values
  std::size_t negative_modes = 0;
  double omega_max = 0.0;        // [rad/s]
  std::vector<double> bin_edges; // bins + 1 edges [rad/s]
  std::vector<double> dos;       // D per bin [s/rad]
  double omega_star = 0.0;       // [rad/s] (0 if undefined)
  double trace_check = 0.0;      // |sum omega^2 - tr(M^-1 H)| / tr(M^-1 H) (the sum rule; round-off)
  double seconds = 0.0;
  std::string BriefReport() const;
};

// From force-bearing contacts (ForceContacts) of n particles with radii `radius` [m]. Error for
// invalid options, more than max_dofs degrees of freedom, or no rigid network.
VibrationalSpectrum ComputeVibrationalSpectrum(const SpectrumOptions& options, const std::vector<PairContact>& contacts,
                                               const std::vector<double>& radius);

// The JSON forms (moduli --json, sweep.json): of the lowest modes (termination, message,
// network, rattlers, dofs, eigenvalues_n_per_m, mean_diagonal_n_per_m, zero_threshold_n_per_m,
// sigma_n_per_m, zero and negative modes, free_spins, jammed, iterations, solves, timings) and
// of a vibrational density of states (modes, omega_star_rad_s, omega_max_rad_s,
// negative_modes, sum_rule_error, density_kg_m3: the grain density [kg/m^3] it was computed for).
nlohmann::json ModesJson(const LowestModesSummary& m);
nlohmann::json SpectrumJson(const VibrationalSpectrum& v, double density);

}  // namespace jampack
