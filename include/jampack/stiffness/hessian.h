#pragma once
// The stiffness (Hessian) matrix of a frictionless packing and its strain derivatives.
//
// Input: a contact list (PairContact from ComputeEnergy, or built by hand for lattices): per
// contact the particles i < j, the branch vector d = x_j(image) - x_i [m], the normal force
// F = dU/d(delta) >= 0 [N] and the normal stiffness k = dF/d(delta) [N/m]. Nothing else about
// the box is needed, so any (also triclinic) cell works.
//
// Hessian (3N' x 3N', N/m): H = d^2U / dx dx over the kept particles. Each contact adds its
// PairStiffnessBlock K = k n n^T - (F/r)(I - n n^T) (n = d/r; the transverse term is the
// pre-stress term, negative for repulsive contacts): +K on the (i,i) and (j,j) blocks, -K on
// (i,j) and (j,i). Assembled by BlockAssembler with block size 3; the frictional stage adds a
// 6 x 6 block per particle (rotations) through the same assembler.
//
// Strain derivatives Xi (3N' x 6, N): Xi[:, a] = d^2U / dx de_a for the six Voigt strains
// e = (e_xx, e_yy, e_zz, 2 e_yz, 2 e_xz, 2 e_xy) (engineering shear strains). A homogeneous
// strain e moves each branch vector affinely, d -> d + E d, with E the symmetric strain tensor
// (E_yz = E_zy = e_4 / 2, ...); then dU/dx_j changes by K E d and dU/dx_i by -K E d, so
//   Xi_j[:, a] += K E_a d,   Xi_i[:, a] -= K E_a d,
// E_a the unit tensor of Voigt component a (1 on the diagonal entry, or 1/2 on both
// off-diagonal entries of a shear). Xi^T u is the change of V sigma (tension positive, Voigt
// rows) caused by non-affine displacements u, when the packing is in force balance.
//
// Rattlers: particles with fewer than min_contacts contacts among the others, removed
// recursively on this contact list (RecursiveRattlers); their rows and columns and every contact
// touching one are left out. The frictionless rule is min_contacts = 4 = d + 1.
//
// Translations: a periodic packing has three zero modes (rigid translations). With
// pin_one_particle, the kept particle with the most contacts (lowest index on ties) is pinned:
// its three rows and columns are removed too. This changes nothing physical: every column of Xi
// sums to zero over particles (each contact adds +v and -v), so the non-affine response of the
// pinned system differs from the pseudo-inverse solution H^+ Xi only by a rigid translation,
// which moves no branch vector and changes no stress. The remaining matrix is positive definite
// exactly when the packing has no zero mode beyond the translations.
#include "jampack/soft/energy.h"
#include "jampack/stiffness/block_assembler.h"

#include <Eigen/Dense>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace jampack {

// Voigt order of the stiffness module: xx, yy, zz, yz, xz, xy.
using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Vector6 = Eigen::Matrix<double, 6, 1>;
// Symmetric unit strain tensor of Voigt component a (shear components: 1/2 off the diagonal).
Mat3 VoigtUnitStrain(int a);
// The (row, column) of the tensor component of Voigt index a.
void VoigtPair(int a, int* i, int* j);
// Symmetric strain tensor of a Voigt strain vector (engineering shear strains).
Mat3 StrainTensor(const Vector6& e);
// Voigt vector of a symmetric stress tensor (no factors of 2).
Vector6 StressVoigt(const Mat3& s);

struct StiffnessOptions {
  int min_contacts = 4;          // rattler rule (fewer contacts: removed, recursively); 0 keeps all
  bool pin_one_particle = true;  // remove the three translations by pinning one particle
  bool IsValid(std::string* why) const;
};

struct StiffnessSystem {
  std::size_t n = 0;                 // particles in the input
  std::vector<char> rattler;         // 1 for removed rattlers
  std::size_t n_rattlers = 0;
  std::size_t pinned = std::numeric_limits<std::size_t>::max();  // pinned particle, or max()
  std::vector<std::int64_t> node_block;  // block index of each particle, -1 if left out
  std::vector<std::size_t> kept;         // indices (into the input list) of contacts between non-rattlers
  SparseMatrix hessian;              // upper triangle, dofs() x dofs(), [N/m]
  Eigen::MatrixXd xi;                // dofs() x 6, [N]
  std::size_t dofs() const { return static_cast<std::size_t>(xi.rows()); }
};

// The network a stiffness matrix is built on, from the pairs (i, j) of n particles: rattlers
// removed recursively (fewer than min_contacts contacts, RecursiveRattlers), the indices of the
// pairs between kept particles, and with pin_one_particle the kept particle with the most of
// them (lowest index on ties) as the pinned one. Shared by the frictionless and frictional
// matrices.
struct StiffnessNetwork {
  std::vector<char> rattler;
  std::size_t n_rattlers = 0;
  std::vector<std::size_t> kept;
  std::size_t pinned = std::numeric_limits<std::size_t>::max();
};
StiffnessNetwork SelectStiffnessNetwork(std::size_t n, const std::vector<std::pair<std::size_t, std::size_t>>& pairs,
                                        int min_contacts, bool pin_one_particle);

// Assembles H and Xi from the contact list of n particles (contact indices < n, else Error).
StiffnessSystem AssembleStiffness(const std::vector<PairContact>& contacts, std::size_t n,
                                  const StiffnessOptions& options = {});

}  // namespace jampack
