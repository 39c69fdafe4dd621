#pragma once
// Input limits: the ranges every command and every reader accepts (README "Input limits").
// One place, so that the CLI, the readers and the library stages refuse the same things.
//
// Why these values (measured at 6f2d924 unless said otherwise):
//  - radii [1e-12, 1e12] m: r^3 must neither underflow nor overflow in the solid volume, the
//    box size and Hertz energies (E* R^3 ~ 1e10 R^3 J); 1e-300 and 1e300 crashed the random-gas
//    set-up. The range spans a picometre to ten times the Earth-Sun distance, with margins of
//    more than 1e200 to the limits of double arithmetic.
//  - size ratio max/min radius <= 100: the event-driven engine sizes its cells and bounding
//    spheres by the largest sphere, so the events per jamming grow with the ratio (N = 200,
//    bi:0.5:R to jamming: 0.7e6 events at R = 10, 3.4e6 (3 s) at R = 100); at R = 1e6, or one
//    radius of 1e-12 m among 1e-4 m, a run no longer progresses.
//  - growth rate <= 0.1: Lubachevsky-Stillinger growth is a quasi-equilibrium method only while
//    the spheres grow slower than they move: at rate 1 (0.3) the "jammed" packing ended at
//    phi = 0.45 (0.58) without a single rigid contact, at rate 10 the run never ended. Between
//    0.03 and 0.1 small packings can still jam locally (N = 1000, rate 0.05: no rigid network);
//    RunHardSphere reports that as a failure rather than refusing the rate (targets in phi below
//    jamming, e.g. dem --protocol's start at rate 0.1, are fine).
//  - jamming pressure <= 1e13: --jam-pressure 1e20 ran forever at Z ~ 3e14 (round-off floor).
//  - packing fraction of a state file <= 0.95: compress targets stop at 0.9; a sum of sphere
//    volumes near or beyond the box volume is a corrupted file (a radius exponent off by a few
//    digits gave phi = 9.7e22), not a packing. Box lengths [1e-12, 1e18] m for the same reason.
//  - N <= 2^31 - 1 (the engines index particles with int), and the memory estimated before the
//    allocation must fit in 80 % of the machine's memory (kGenerateBytesPerParticle).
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
