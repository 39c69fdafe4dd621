#pragma once
// The stiffness matrix of a frictional packing (translations and rotations, tangential Mindlin
// springs, sliding contacts) and its moduli. docs/frictional.md ("The frictional stiffness
// matrix") has the derivation and the rules.
//
// Unknowns per kept grain: its translation x (3) and R theta (3; theta its rotation increment, R
// its radius), so every block has the units of a stiffness [N/m]. Generalised forces: F and T / R.
//   K  = -d(F, T/R) / d(x, R theta)       (dofs x dofs, NOT symmetric in general) [N/m]
//   Xi = -d(F, T/R) / d e                 (dofs x 6, e the Voigt strain applied affinely) [N]
//   S  =  d(V sigma_t) / d(x, R theta)    (6 x dofs, sigma_t the tension-positive stress) [N]
// from the per-contact blocks of kernel::LinearisedContact (contact/mindlin.h), the
// linearisation of the quasi-static stage's own law at fixed history (soft/frictional.h). With
// a conservative law S = Xi^T and K = H, the frictionless Hessian (stiffness/hessian.h); here
// the pre-stressed tangential springs (the geometric terms) and the sliding contacts (the cap
// follows F_n) make K non-symmetric, so the relaxed moduli come from an LU factorisation:
//   C = C_aff - (1/V) S K^-1 Xi,
//   C_aff e = (1/V) d(V sigma_t)|affine - sigma_t tr(E),
// which for a frictionless packing is moduli.h's Born + pre-stress tensor, term by term.
//
// Rules (documented in docs/frictional.md):
//   * friction mu = 0 (no contact can carry a tangential force): no rotational unknowns, the
//     frictionless rattler rule (min_contacts = 4): K, Xi, S and C are moduli.h's.
//   * mu > 0: rattlers are grains with fewer than min_contacts (default 2) contacts, removed
//     recursively; every other grain keeps its three rotations. A sticking contact resists
//     relative tangential motion with k_t = 8 G* a; a sliding one (|F_t| = mu F_n) takes the
//     loading branch of the Coulomb return mapping: no stiffness along its slip direction.
//   * Translations: one grain pinned (three rigid translations). A spin left free by its
//     contacts (a grain whose contact normals are all parallel: FrictionalStiffnessOptions::
//     spin_tolerance) is a zero mode, not an instability: it is pinned (PinFreeSpins) for the
//     stability test and the solve, and counted (ModuliSummary::free_spins).
//   * Stability: the packing is reported stable (ModuliSummary::positive_definite) when the
//     symmetric part of K is positive definite after pinning: then every small motion of the
//     grains costs positive work against the contact forces.
#include "jampack/soft/frictional.h"
#include "jampack/stiffness/modes.h"
#include "jampack/stiffness/moduli.h"

#include <Eigen/Sparse>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace jampack {

struct FrictionalStiffnessOptions {
  double friction = 0.0;        // Coulomb mu of the contacts (>= 0; 0: the frictionless limit)
  int min_contacts = 2;         // rattler rule when mu > 0 (mu = 0 always uses 4)
  bool pin_one_particle = true; // remove the three translations by pinning the best-connected grain
  // Free spins: a motion v of one grain (its translation and R theta, the others held) is free
  // when it is an eigenvector of the symmetric part of the grain's own 6x6 diagonal block of K
  // with an eigenvalue at most spin_tolerance times the mean diagonal of K: its contacts leave it
  // (nearly) without stiffness. That is a rotation about an axis through all of its contact
  // points: a grain with two contacts turning about the line through them (a pure spin when they
  // are diametrically opposite), or any spin without tangential stiffness. In (0, 1); 1e-8 as
  // modes.h's zero-mode tolerance.
  double spin_tolerance = 1e-8;
  bool IsValid(std::string* why) const;
};

struct FrictionalStiffnessSystem {
  std::size_t n = 0;
  std::vector<char> rattler;
  std::size_t n_rattlers = 0;
  std::size_t pinned = std::numeric_limits<std::size_t>::max();
  bool rotations = false;                     // rotational unknowns present (mu > 0)
  std::vector<std::int64_t> translation_dof;  // first of the grain's 3 translation unknowns, or -1
  std::vector<std::int64_t> rotation_dof;     // first of its 3 rotation unknowns (R theta), or -1
  std::vector<std::size_t> kept;              // contacts between kept grains (indices into the input)
  std::size_t sliding = 0;                    // of them sliding
  struct FreeSpin {
    std::size_t grain;
    Eigen::Matrix<double, 6, 1> motion;  // unit: (translation, R theta); translation 0 for the pinned grain
  };
  std::vector<FreeSpin> free_spins;           // (spin_tolerance above)
  Eigen::SparseMatrix<double> stiffness;      // K, full, dofs x dofs [N/m]
  Eigen::MatrixXd xi;                         // dofs x 6 [N]
  Eigen::MatrixXd stress_response;            // S, 6 x dofs [N]
  Matrix6 affine_response = Matrix6::Zero();  // V d sigma_t / d e at fixed volume, affine [N m]
  Mat3 tension_volume = Mat3::Zero();         // V sigma_t of the kept contacts (tension positive) [N m]
  std::size_t dofs() const { return static_cast<std::size_t>(xi.rows()); }
};

// Assembles K, Xi and S from the contacts of n grains (FrictionalContacts). Error for invalid
// options or contacts.
FrictionalStiffnessSystem AssembleFrictionalStiffness(const std::vector<FrictionalContact>& contacts, std::size_t n,
                                                      const FrictionalStiffnessOptions& options);

// Adds k v v^T to the diagonal block of the grain of every free spin v of `sys` in `m` (K or its
// symmetric part, full storage, the layout of sys): the spins become stiff, a zero mode that is
// not an instability lifted away. A free spin moves no contact point, so it carries no force and
// no stress (S v = 0 and v^T Xi = 0 to first order): the moduli are unchanged.
void PinFreeSpins(const FrictionalStiffnessSystem& sys, double k, Eigen::SparseMatrix<double>* m);

// Force and generalised-torque balance of a contact list: max_i max(|F_i|, |T_i| / R_i) / <F_n>.
double FrictionalResidual(const std::vector<FrictionalContact>& contacts, std::size_t n);

// Moduli of a frictional packing from its contacts (ModuliSummary as moduli.h, with `frictional`
// set). options.min_contacts is the rattler rule when friction > 0; options.solver kDense uses a
// dense LU (small systems), the others UMFPACK's sparse LU (SuiteSparse); the
// stability test uses CHOLMOD on the symmetric part. Error when out of balance beyond
// options.max_residual (unless require_equilibrium is false).
// With `keep`, a positive definite factorisation of the symmetric part (one grain pinned) is
// handed over there for LowestFrictionalModes of the same contacts (moduli.h's `keep`).
ModuliSummary ComputeFrictionalModuliFromContacts(const ModuliOptions& options, double friction,
                                                  const std::vector<FrictionalContact>& contacts, std::size_t n,
                                                  double volume, double phi = 0.0,
                                                  std::unique_ptr<PinnedFactor>* keep = nullptr);

// The same for a state with its stored history, under the frictional law `law` (its material
// with friction mu).
ModuliSummary ComputeFrictionalModuli(const ModuliOptions& options, const FrictionalOptions& law, const State& state);

// The stability spectrum of a frictional packing: the k lowest eigenvalues of the symmetric part
// Ks = (K + K^T)/2 of the frictional stiffness matrix beyond the three rigid translations, by
// modes.h's method (shift-invert Lanczos on a CHOLMOD factor, translations projected out, no
// grain pinned; dense below the Lanczos size). q^T K q = q^T Ks q is the second-order work of a
// small motion q of the grains along the loading tangent (Hill's criterion): a negative
// eigenvalue is a motion that releases work (with sliding contacts usually their non-symmetric
// coupling mu k_n s n^T), a zero one a motion that costs none (a free spin: a grain whose
// contact normals are all parallel; a floppy motion). `jammed` is true when there is neither:
// the same test as ComputeFrictionalModuli's positive_definite, with the eigenvalues that say
// how far from it. options.min_contacts is the rattler rule (2 for mu > 0; mu = 0 gives the
// frictionless Hessian and its rule, 4, as moduli). krylov_dimension 0 means max(3k, k + 40) here
// (sliding contacts cluster the low spectrum). `reuse`: the moduli's factor of the same matrix,
// as LowestModesFromContacts (modes.h). Units: N/m, as modes.h.
LowestModesSummary LowestFrictionalModes(const LowestModesOptions& options, double friction,
                                         const std::vector<FrictionalContact>& contacts, std::size_t n,
                                         const PinnedFactor* reuse = nullptr);

}  // namespace jampack
