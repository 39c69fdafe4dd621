#pragma once
// Frictionless soft-sphere energy, forces and virial stress of a packing (SI units).
//
// One loop over the Verlet pairs calls the contact law's evaluator once per pair; the same
// evaluator (ContactLaw::Evaluate) serves energy, forces and (in stiffness/) the pair stiffness
// block PairStiffnessBlock().
//
// Sign conventions:
//   d = x_j(image) - x_i = minimum image of x_j - x_i (branch vector from i to j), r = |d|,
//   n = d/r, overlap delta = R_i + R_j - r, F_n = dU/d(delta) >= 0 (repulsive).
//   Force on j from i: +F_n n; on i from j: -F_n n. forces = -grad U.
//   Stress: sigma_ab = (1/V) sum_contacts f_a d_b with f = +F_n n the force on j from i and d the
//   branch vector from i to j (equivalently force on i and branch from j to i). Compressive
//   stress is POSITIVE: a compressed (repulsive) packing has p = tr(sigma)/3 > 0, and
//   p = -dU/dV under isotropic affine strain. No kinetic term.
#include "jampack/contact/hertz.h"
#include "jampack/contact/law.h"
#include "jampack/contact/material.h"
#include "jampack/core/packing.h"
#include "jampack/core/types.h"
#include "jampack/neighbor/verlet_list.h"

#include <cstddef>
#include <string>
#include <vector>

namespace jampack {

// One contact (delta > 0) found by ComputeEnergy.
struct PairContact {
  std::size_t i = 0, j = 0;      // i < j
  double overlap = 0.0;          // delta [m]
  double normal_force = 0.0;     // F_n [N]
  double stiffness = 0.0;        // k_n = dF_n/d(delta) [N/m]
  Vec3 branch = Vec3::Zero();    // d = x_j + h*shift - x_i [m]
  Vec3 shift = Vec3::Zero();     // periodic image of j (integers stored as doubles)
  // Tangential force on i [N] (on j the opposite): zero from the frictionless laws; a frictional
  // state's stored history, attached by StateContactForces (analysis/contact_forces.h).
  Vec3 tangential = Vec3::Zero();
};

struct EnergyResult {
  double energy = 0.0;           // total elastic energy U [J]
  std::vector<Vec3> force;       // force on each particle, -dU/dx_i [N]
  Mat3 stress = Mat3::Zero();    // virial stress [Pa], compressive positive (see above)
  double pressure = 0.0;         // tr(stress)/3 [Pa]
  std::size_t n_contacts = 0;    // pairs with delta > 0
  double max_overlap = 0.0;      // max over contacts of delta / ((R_i+R_j)/2) (= delta/R for equal R)
  std::vector<PairContact> contacts;  // filled only when asked for
};

// Energy, forces, stress and (if with_contacts) the contact list. The list must be up to date
// for this packing (list.NeedsRebuild(packing) false, else Error); the law must be valid.
EnergyResult ComputeEnergy(const Packing& packing, const ContactLaw& law, const VerletList& list,
                           bool with_contacts = true);

// The contact network for State::contacts: (i, j, shift, normal force); tangential = 0.
std::vector<Contact> ToContacts(const EnergyResult& result);

}  // namespace jampack
