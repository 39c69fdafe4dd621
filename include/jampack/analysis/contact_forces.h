#pragma once
// The contact forces of a state, by one rule for every output that shows them (VTK files,
// LAMMPS dumps, `jampack analyze`), and the per-particle figures that follow from them.
//
// StateContactForces(state, law) returns, in this order of preference:
//  1. the packing has overlaps (some pair with delta = R_i + R_j - r > kRoundOffOverlap (R_i + R_j);
//     smaller overlaps are the round-off of an event-driven packing's contacts): the force-bearing
//     contacts of the law at the current geometry (ForceContacts: delta > 0, F_n = F(delta) > 0).
//     Stored state.contacts are ignored: the forces follow from the positions.
//  2. no overlaps (a hard-sphere state), but state.contacts carries forces (some normal_force
//     != 0, e.g. imported from LAMMPS): the stored contacts with normal_force > 0, with
//     branch = x_j + h*shift - x_i from the positions and the stored shift, overlap = R_i + R_j
//     - |branch| (<= 0 here), stiffness 0.
//  3. otherwise the geometric contacts (FindContacts, default gap tolerance 1e-9 of R_i + R_j)
//     with zero force and stiffness; branch from the minimum image, shift its periodic image.
// Every contact has i < j, sorted by (i, j) in cases 2 and 3 (case 1: ComputeEnergy's order).
// A frictional state (HasTangentialForces) has its stored tangential forces attached to the
// contacts of the list in every case (PairContact::tangential, matched by pair and image).
// The "force-bearing contacts" below are the contacts of this list (in case 3, geometric ones).
// Units: SI (N, m). Orthorhombic boxes only (Error otherwise, or for an invalid state or law).
#include "jampack/core/packing.h"
#include "jampack/soft/energy.h"

#include <cstddef>
#include <vector>

namespace jampack {

// Overlaps below this fraction of R_i + R_j do not make a state soft (hard-sphere round-off).
inline constexpr double kRoundOffOverlap = 1e-10;

std::vector<PairContact> StateContactForces(const State& state, const ContactLaw& law);

// Some stored contact carries a tangential force (a DEM, frictional-stage or LAMMPS-imported
// frictional state): its stress, balance and rattlers follow the frictional rules.
bool HasTangentialForces(const State& state);

// Grains needed by a non-rattler: 4 (d + 1) frictionless, 2 with friction (a grain held by two
// contacts with friction can be in force and torque balance).
inline int RattlerMinContacts(bool frictional) { return frictional ? 2 : 4; }

// The virial stress (1/V) sum f_j (x) branch over the contacts, normal and tangential forces,
// compressive positive [Pa].
Mat3 ContactStress(const Packing& packing, const std::vector<PairContact>& contacts);

// Largest net torque |sum R b x t| on a grain over R_i <F_n> (contact points on the surfaces,
// lever arms R_i as the DEM's); 0 without tangential forces.
double ResidualTorque(const Packing& packing, const std::vector<PairContact>& contacts);

// Case 3 alone: the geometric contacts (FindContacts with its defaults: any overlap counts, or a
// gap below 1e-9 (R_i + R_j)) as PairContacts with zero force; overlap = R_i + R_j - r.
std::vector<PairContact> GeometricContacts(const Packing& packing);

// Contacts of each of the n particles in `contacts` (Error for an index >= n).
std::vector<int> ContactCoordination(std::size_t n, const std::vector<PairContact>& contacts);

// Rattlers (1) of the contact list: recursive removal of particles with fewer than min_contacts
// contacts (RecursiveRattlers; 4 = d + 1 for frictionless spheres in 3-D).
std::vector<char> ContactRattlers(std::size_t n, const std::vector<PairContact>& contacts, int min_contacts = 4);

}  // namespace jampack
