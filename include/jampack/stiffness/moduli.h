#pragma once
// Elastic moduli of a frictionless packing from its stiffness matrix: the full Voigt 6 x 6
// tensor, affine (Born + pre-stress) and relaxed (non-affine), isotropic K and G, the individual
// shear components, G/K, the effective-medium (EMT) predictions, and a rigidity verdict.
//
// Definition (the convention of this module). C is the matrix of STRESS-STRAIN COEFFICIENTS of
// the pre-stressed packing: the linear response of the Cauchy stress, TENSION POSITIVE, to a
// small symmetric homogeneous strain applied to the box and (affinely) to every particle, the
// particles then relaxing to force balance:
//     d sigma_t = C e,   e = (e_xx, e_yy, e_zz, 2e_yz, 2e_xz, 2e_xy) (Voigt, engineering shear),
//     sigma_t = -sigma, sigma the virial stress of energy.h (compression positive).
// (Wallace's B_ijkl; "stress-strain coefficients" of a stressed solid. It is what a simulation
// that strains the box and re-minimises measures, and what the tests compare against.) With
//     C_born_ijkl = (1/V) d^2U/d eta_ij d eta_kl = (1/V) sum_c (k + F/r) r^2 n_i n_j n_k n_l
// the second derivative of the energy in the Lagrangian strain eta (k = dF/d delta, F >= 0 the
// repulsive normal force, r the centre distance, n the unit branch vector), the affine
// coefficients are
//     C_aff_ijkl = C_born_ijkl + (1/2)(d_ik s_jl + d_il s_jk + d_jk s_il + d_jl s_ik) - s_ij d_kl,
// with s = sigma_t the tension-positive stress of the (kept) network and d the Kronecker delta.
// For an isotropic pressure p (s = -p I): C11 = C_born11 - p, C12 = C_born12 + p,
// C44 = C_born44 - p, and K = (C11 + 2 C12)/3 = -V dp/dV. The relaxed coefficients subtract the
// non-affine part,
//     C = C_aff - (1/V) Xi^T H^-1 Xi      (H, Xi: hessian.h; translations pinned),
// exact in force balance (the residual force enters at first order: the state is checked).
// C_aff is not symmetric when the stress is anisotropic (the -s_ij d_kl term); the isotropic
// averages use its symmetric part.
//
// Isotropic averages (Voigt-type: projections on the isotropic tensors, exact for an isotropic
// medium; cubic symmetry gives K = (C11 + 2C12)/3, G = (C11 - C12 + 3 C44)/5):
//     K = [C11 + C22 + C33 + 2(C12 + C13 + C23)] / 9          (= -dp / d(volumetric strain))
//     G = [C11 + C22 + C33 - (C12 + C13 + C23) + 3(C44 + C55 + C66)] / 15
// Shear components reported: C44, C55, C66 (simple shears yz, xz, xy) and the three pure shears
// (C11 + C22 - 2 C12)/4 (xx-yy), (C22 + C33 - 2 C23)/4, (C11 + C33 - 2 C13)/4. Since
// Xi^T H^-1 Xi is positive semi-definite, K <= K_aff and G <= G_aff (up to round-off).
//
// Rigidity. The packing is rigid when every homogeneous strain costs energy: the smallest
// eigenvalue of the symmetric part of C in Mandel form (shear rows and columns scaled by sqrt 2,
// so that the eigenvalues are those of the tensor: 3K and 2G for an isotropic medium) is
// above rigidity_tolerance times the largest. A Hessian that is not positive definite after
// pinning (a zero mode beyond the translations: floppy, or not a minimum) is reported beside it;
// rigid and positive definite together certify a jammed (rigid, stable) network.
//
// Singular Hessian. If the factorisation says "not positive definite" (or its pivot ratio is
// below singular_pivot_ratio), the solve is repeated
// with H + lambda I, lambda = regularization * (mean diagonal entry of H), and the summary says
// so (regularized, shift). Strain-coupled zero modes then give a large negative modulus (the
// packing cannot resist that strain); uncoupled ones (local floppy modes) change nothing to
// O(lambda). If even H + lambda I is not positive definite (negative eigenvalues: not an energy
// minimum), ComputeModuli throws Error.
//
// EMT (physics.md section 2; Hertz law only, identical-sphere formulae applied with the grain
// moduli G, nu of the law's material, Z = contacts per non-rattler, phi, p the virial pressure):
//     K_emt = [Z^2 phi^2 G^2 p / (18 pi^2 (1 - nu)^2)]^(1/3),
//     G_emt = (3/5) K_emt (frictionless), G_emt_noslip = 3(5 - 4nu)/(5(2 - nu)) K_emt.
//
// Units: SI. Moduli and stresses in Pa, stiffnesses in N/m, volume in m^3.
#include "jampack/core/packing.h"
#include "jampack/soft/energy.h"
#include "jampack/stiffness/hessian.h"
#include "jampack/stiffness/sparse_cholesky.h"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace jampack {

struct ModuliOptions {
  ContactLaw law;                  // the law the state was minimised with (default: Hertz glass)
  int min_contacts = 4;            // rattler rule, recursive (frictionless: d + 1 = 4)
  // Refuse (Error) a state whose residual max_i |F_i| / <F_n> (all particles, all contacts)
  // exceeds max_residual, unless require_equilibrium is false (then the summary warns).
  double max_residual = 1e-6;
  bool require_equilibrium = true;
  enum class Solver {
    kCholmod,     // SuiteSparse CHOLMOD (supernodal or simplicial, its choice)
    kEigenLdlt,   // Eigen::SimplicialLDLT (AMD ordering), for comparison
    kDense,       // dense Eigen LDLT; small systems only (tests)
    kUmfpack,     // frictional matrices only: UMFPACK's sparse LU, the direct path (comparison)
  };
  // Frictional (non-symmetric) matrices: kCholmod is GMRES preconditioned by the CHOLMOD factor
  // of the symmetric part, falling back to UMFPACK; kUmfpack the LU alone; kDense a dense LU;
  // kEigenLdlt is refused. Frictionless: kUmfpack is refused.
  Solver solver = Solver::kCholmod;
  double regularization = 1e-10;   // relative shift for a singular Hessian (see above), > 0
  double rigidity_tolerance = 1e-6;  // relative smallest Mandel eigenvalue for "rigid", > 0
  // A factorisation whose pivot ratio (smallest / largest pivot: diag(L)^2 of LL^T, or D of
  // LDL^T) is below this is treated as "not positive definite": a zero mode whose pivot round-off
  // left slightly positive. 1e-13 ~ 500 machine epsilons.
  double singular_pivot_ratio = 1e-13;
  bool IsValid(std::string* why) const;
};
// True when the two option sets give the same ModuliSummary for the same contacts: every field
// that shapes the result is compared (the law, the rattler rule, the solver and its tolerances),
// not the equilibrium check, which only refuses or warns. A field added to ModuliOptions that
// changes results belongs here too (the verdict reuses a caller's moduli through this).
bool SameModuliResult(const ModuliOptions& a, const ModuliOptions& b);
const char* SolverName(ModuliOptions::Solver s);
// "cholmod", "eigen", "dense" or "umfpack" -> the solver; Error naming the choices otherwise.
ModuliOptions::Solver SolverFromName(const std::string& name);

// Shear moduli of the six shear modes [Pa].
struct ShearComponents {
  double yz = 0.0, xz = 0.0, xy = 0.0;             // C44, C55, C66
  double xx_yy = 0.0, yy_zz = 0.0, xx_zz = 0.0;    // (C11 + C22 - 2 C12)/4, ...
};

struct ModuliSummary {
  std::string message;             // one line: solver path, regularisation, warnings
  // Network
  std::size_t n = 0, n_rattlers = 0, n_nonrattlers = 0;
  std::size_t contacts = 0;        // all contacts given
  std::size_t contacts_nonrattler = 0;
  double z_nonrattler = 0.0;       // 2 N_c / N'
  std::size_t pinned = 0;          // particle whose translations were removed
  double volume = 0.0;             // [m^3]
  double phi = 0.0;                // packing fraction (0 when unknown)
  Mat3 stress = Mat3::Zero();      // virial stress of all contacts [Pa], compressive positive
  double pressure = 0.0;           // tr(stress)/3 [Pa]
  Mat3 stress_kept = Mat3::Zero(); // same, of the contacts between non-rattlers (used in C_aff)
  double residual = 0.0;           // max_i |F_i| / <F_n> over all particles
  double removed_force = 0.0;      // largest normal force on a removed (rattler) contact / <F_n>
  // Solve
  std::size_t dofs = 0;            // 3 (N' - 1)
  std::int64_t hessian_nonzeros = 0;  // stored entries, upper triangle
  std::string solver;
  int solve_iterations = 0;        // frictional: GMRES steps (0 for a direct solve)
  double solve_residual = 0.0;     // frictional: max over strains of |Xi - K x| / |Xi|
  CholeskyInfo factor;             // CHOLMOD figures (factor_nonzeros, ordering, ...)
  bool positive_definite = false;  // H (pinned) positive definite: no zero mode beyond translations
  bool regularized = false;        // solved with H + shift I
  double shift = 0.0;              // [N/m]
  // Tensors [Pa], Voigt order xx, yy, zz, yz, xz, xy
  Matrix6 c_born = Matrix6::Zero();     // (1/V) d^2U/d eta^2
  Matrix6 c_affine = Matrix6::Zero();   // affine stress-strain coefficients (Born + pre-stress)
  Matrix6 c_relaxed = Matrix6::Zero();  // with the non-affine relaxation
  // Isotropic averages [Pa]
  double bulk_affine = 0.0, bulk = 0.0;    // K
  double shear_affine = 0.0, shear = 0.0;  // G
  ShearComponents shear_components, shear_components_affine;
  double g_over_k = 0.0, g_over_k_affine = 0.0;
  // Effective-medium theory (Hertz only; emt_available false otherwise) [Pa]
  bool emt_available = false;
  double bulk_emt = 0.0, shear_emt = 0.0, shear_emt_noslip = 0.0;
  // Rigidity
  bool rigid = false;
  double min_eigenvalue = 0.0, max_eigenvalue = 0.0;  // Mandel form, symmetric part of C [Pa]
  // Frictional packings (stiffness/frictional_stiffness.h): rotations and tangential springs
  bool frictional = false;
  double friction = 0.0;           // mu
  std::size_t sliding = 0;         // kept contacts at the Coulomb cap
  std::size_t free_spins = 0;      // rotation axes the contacts leave free (pinned: zero modes, not instabilities)
  bool rotations = false;          // rotational unknowns in the matrix
  // Generalised isostatic count with fully mobilised (sliding) contacts, Shundyak, van Hecke &
  // van Saarloos, PRE 75, 010301 (2007): d N_c - N_m = d(d+1)/2 N' gives, in 3D,
  // Z_iso^m = 4 + 2 N_m / (3 N') (N_m the sliding kept contacts, N' the non-rattlers).
  double z_iso_generalised = 0.0;
  // Wall times [s]
  double assembly_seconds = 0.0, factor_seconds = 0.0, solve_seconds = 0.0, wall_seconds = 0.0;

  std::string BriefReport() const;
};

// Moduli of a packing in force balance under `options.law`: contacts from ComputeEnergy
// (orthorhombic box), then ComputeModuliFromContacts. Error if the state is not in equilibrium
// (see max_residual), options or packing invalid.
ModuliSummary ComputeModuli(const ModuliOptions& options, const Packing& packing);

// The same from a contact list of n particles in a cell of volume [m^3] (any cell shape:
// lattices built by hand, triclinic boxes). phi (0 = unknown) only feeds the EMT line.
// The residual is computed from the contact list itself (sum of contact forces per particle).
// With `keep`, a positive definite CHOLMOD factorisation of the Hessian is handed over there
// (sparse_cholesky.h's PinnedFactor; left empty otherwise), so that LowestModesFromContacts of
// the same contacts need not factorise again; without it the factor is freed on return.
ModuliSummary ComputeModuliFromContacts(const ModuliOptions& options, const std::vector<PairContact>& contacts,
                                        std::size_t n, double volume, double phi = 0.0,
                                        std::unique_ptr<PinnedFactor>* keep = nullptr);

// The force-bearing contacts (delta > 0) of a packing under a law: ComputeEnergy with a fresh
// neighbour list (orthorhombic box; Error otherwise or for an invalid packing or law).
std::vector<PairContact> ForceContacts(const Packing& packing, const ContactLaw& law);
// Force balance of a contact list: max_i |sum of contact forces on i| / <F_n> (0 without contacts).
double ResidualForce(const std::vector<PairContact>& contacts, std::size_t n);

// Isotropic averages and Mandel form of a Voigt matrix (exposed for tests and tables).
double IsotropicBulk(const Matrix6& c);
double IsotropicShear(const Matrix6& c);
ShearComponents ShearModes(const Matrix6& c);
Matrix6 MandelSymmetric(const Matrix6& c);

// The onset of shear rigidity along a ladder of states (sweep --moduli): the first step from
// which every later step has G above round-off (G > 1e-8 G_affine; the solve's own error is
// ~1e-10 G_affine). The stricter verdict (every homogeneous strain costs energy,
// ModuliSummary::rigid) is counted beside.
struct RigidityOnset {
  std::size_t steps = 0;        // states along the ladder
  std::size_t rigid_steps = 0;  // of them, ModuliSummary::rigid
  bool found = false;           // false: G is at round-off at the last step
  std::size_t onset_step = 0;   // when found
};
RigidityOnset FindRigidityOnset(const std::vector<ModuliSummary>& moduli);
// Its JSON form (sweep.json "rigidity"): steps, rigid_steps, rule, onset_step (null if none) and
// onset_phi, onset_pressure [Pa] (phi[onset_step], pressure[onset_step]).
nlohmann::json RigidityOnsetJson(const RigidityOnset& onset, const std::vector<double>& phi,
                                 const std::vector<double>& pressure);
nlohmann::json RigidityOnsetJson(const std::vector<ModuliSummary>& moduli, const std::vector<double>& phi,
                                 const std::vector<double>& pressure);  // FindRigidityOnset, then the above

// The JSON form of the summary (`jampack moduli --json`): counts, volume_m3, phi, pressure and
// sigma [Pa], residuals, the factorisation's figures, the solver, C affine/relaxed/Born [Pa]
// (Voigt order xx yy zz yz xz xy), K and G affine and relaxed [Pa], the shear components, G/K,
// EMT, the frictional figures, the rigidity verdict and the smallest eigenvalue of C.
nlohmann::json ModuliSummaryJson(const ModuliSummary& s);

}  // namespace jampack
