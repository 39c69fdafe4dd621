#pragma once
// Input limits: the ranges every command and every reader accepts (README "Input limits").
// One place, so that the CLI, the readers and the library stages refuse the same things.
//
// Why these values:
//  - radii [1e-12, 1e12] m: r^3 must neither underflow nor overflow in the solid volume, the
//    box size and Hertz energies (E* R^3 ~ 1e10 R^3 J); 1e-300 and 1e300 crashed the random-gas
//    set-up. The range spans a picometre to ten times the Earth-Sun distance, with margins of
//    more than 1e200 to the limits of double arithmetic.
//  - size ratio max/min radius <= 100: the event-driven engine sizes its cells and bounding
//    spheres by the largest sphere; at a ratio of 1e6 a run no longer progresses (each small
//    sphere scans every sphere in its cell, and the mean diameter the growth rate refers to is
//    dominated by the large spheres). Published LS work goes to 1:10 (Hopkins et al. 2011 use
//    up to 1:100 for bidisperse); beyond 100 the small spheres are rattlers of a packing of the
//    large ones anyway.
//  - growth rate <= 0.1: Lubachevsky-Stillinger growth is a quasi-equilibrium method only while
//    the spheres grow slower than they move (rate << thermal speed); at rate 1 the "jammed"
//    packing ends at phi = 0.46 (not a packing), at rate 10 the run never ends. Skoge et al.
//    (2006) use 1e-1 ... 1e-6.
//  - jamming pressure <= 1e13: --jam-pressure 1e20 ran forever at Z ~ 3e14 (round-off floor).
//  - packing fraction of a state file <= 0.95: compress targets stop at 0.9; the sum of sphere
//    volumes far beyond the box is a corrupted file (a radius exponent off by a few digits), not
//    a packing.
//  - N <= 2^31 - 1 (the engines index particles with int), and the memory estimated before the
//    allocation must fit in the machine's memory (see EstimatedBytesPerParticle).
#include <cstddef>
#include <cstdint>

namespace jampack::limits {

constexpr double kMinRadius = 1e-12;        // [m]
constexpr double kMaxRadius = 1e12;         // [m]
constexpr double kMaxSizeRatio = 100.0;     // max/min radius
constexpr double kMaxGrowthRate = 0.1;      // hard-sphere --rate
// Reduced pressure Z = PV/NkT that may count as jammed: Z ~ 3/(relative gap), and the gaps stop
// shrinking at round-off (~1e-14 relative: Z stalls at 2e14-3e14 at N = 100, the run never ends).
constexpr double kMaxJamPressure = 1e13;
constexpr double kMaxStatePhi = 0.95;       // sum of sphere volumes / box volume of a state
constexpr double kMinBoxLength = 1e-12;     // [m]
constexpr double kMaxBoxLength = 1e18;      // [m]
constexpr std::int64_t kMaxParticles = 2147483647;  // int indices in the engines
// Peak memory of the hard-sphere stage per particle (random gas, event-driven engine with its
// neighbour lists, events, heap and cell grid, the output): measured peak RSS 72 MB at N = 1e5
// and 165 MB at N = 3e5, i.e. ~470 bytes per sphere; doubled for the contact network and the
// writers. (The soft stage needs more; this bound only refuses what cannot even start.)
constexpr double kGenerateBytesPerParticle = 1000.0;

// Physical memory of this machine [bytes] (0 if unknown).
std::uint64_t PhysicalMemoryBytes();

}  // namespace jampack::limits
