#pragma once
// A LAMMPS (29 Sep 2021, GRANULAR package) input deck that runs the same system with the same
// model as jampack's DEM engine (dem/dem.h): THE one place where the model string lives.
//
//   pair_style granular
//   pair_coeff * * hertz/material E c nu tangential mindlin/force NULL x_t mu damping tsuji
//   fix 1 all nve/sphere
//
// Why `mindlin/force`: its history is the elastic tangential FORCE, rotated into the current
// tangent plane each step (magnitude kept) and incremented by -k_t v_t dt with k_t = 8 G* a at
// the current contact radius: the incremental Mindlin rule of physics.md §1 (Yade, Makse).
// `mindlin` keeps the DISPLACEMENT and uses F_t = -k_t(a) xi (secant: a change of a rescales the
// whole force, reversibly); `mindlin_rescale*` also shrinks the history on unloading. With
// NULL, LAMMPS takes k_t = 8 G* from E and nu (G* = E / (4 (2 - nu)(1 + nu)) = G / (2 (2 - nu))).
// E = 2 G (1 + nu) [Pa]; LAMMPS computes E* = E / (2 (1 - nu^2)), as contact/material.h.
// Damping: e = 1: `damping velocity` with coefficient 0 (no damping); kTsujiLammps: `damping
// tsuji` with e; kLogarithmic: `damping tsuji` with the e' of TsujiEquivalentRestitution(e).
// Rolling and twisting: none (LAMMPS defaults).
// Box strain rate: `fix 3 all deform 1 x trate r_x ... remap x` (L = L0 exp(r t), the same box
// lengths as RunDem to round-off). LAMMPS deforms about the box centre and at the end of the
// step (after the second half kick), RunDem about the origin and after the drift: the packings
// are the same up to a rigid shift, and the step order makes them differ by O(rate dt) relative
// (measured 4e-5 for 3 grains at rate dt = 2.5e-6, tests/scripts/dem_lammps.sh).
// Global damping: `fix 2 all langevin 0.0 0.0 1/gamma 1 omega yes` (zero temperature: no random
// force), which damps the spin with (10/3) I / damp: only with spin_damping_ratio = 10/3.
// Not expressible (Error): global damping with another spin damping ratio, the stress servo,
// lever_arm = kRadius (LAMMPS uses R - delta/2).
#include "jampack/contact/material.h"
#include "jampack/core/packing.h"
#include "jampack/dem/dem.h"
#include "jampack/dem/protocol.h"  // DemScheduleSegment

#include <cstdint>
#include <string>

namespace jampack {

// e' in (0, 1] with TsujiAlpha(e') sqrt(4/3) = beta(e) sqrt(2), i.e. LAMMPS's tsuji damping
// coefficient alpha(e') sqrt(m* (4/3) E* a) equals the logarithmic c_n = beta(e) sqrt(m* 2 E* a).
// Error if no such e' exists (e below ~0.03 or above ~0.9995).
double TsujiEquivalentRestitution(double restitution);

// The pair_coeff line for these options and material.
std::string LammpsPairCoeff(const DemOptions& options, const Material& material);

struct LammpsDeckFiles {
  std::string data;   // DIR/data.jampack (atom_style sphere, velocities and angular velocities)
  std::string input;  // DIR/in.jampack
  std::string dump;   // the dump it writes when run in DIR: dump.lammps
};

// Writes DIR/data.jampack and DIR/in.jampack (atomically; DIR is created). The deck runs
// options.steps steps of the time step DemTimeStep() gives, with the Verlet skin of
// RunDem, and dumps "id x y z vx vy vz fx fy fz omegax omegay omegaz tqx tqy tqz" (%.17g,
// sorted by id) every dump_every steps (0 = only the last step) to dump.lammps.
// With `segments` (a protocol's box history, DemProtocolSummary::schedule) the deck replays them
// instead of `run options.steps`: per segment `fix 3 all deform 1 x trate ... remap x` (if the
// rate is not zero), `run steps`, `unfix 3`; the dump is written once at the end (write_dump).
// options.strain_rate must then be zero.
LammpsDeckFiles WriteLammpsDeck(const State& state, const DemOptions& options, const Material& material,
                                const std::string& dir, std::int64_t dump_every,
                                const std::vector<DemScheduleSegment>& segments = {});

}  // namespace jampack
