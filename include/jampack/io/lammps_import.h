#pragma once
// Import of LAMMPS output into a State: one frame of a text dump (`dump custom`) and, optionally,
// the pair forces of the same timestep from a `dump local` of `compute pair/local`.
//
// Dump (ReadLammpsDumpFrame): columns by name, in any order; other columns are ignored (listed in
// meta.lammps.ignored_columns).
//   id                      required; particles are sorted by id (state index = rank of the id)
//   x y z | xu yu zu | xs ys zs | xsu ysu zsu   positions (scaled ones times the box lengths);
//                           stored relative to the lower box bounds, not wrapped
//   radius | diameter       required
//   type                    optional, kept in meta.lammps.types
//   vx vy vz, omegax omegay omegaz   optional -> State::velocity, State::angular_velocity
//   fx fy fz                optional -> LammpsFrame::force (State has no per-particle force)
// The box: "ITEM: BOX BOUNDS pp pp pp" (orthorhombic, periodic). A triclinic header
// "BOX BOUNDS xy xz yz pp pp pp" is accepted when all three tilts are 0, otherwise Error; any
// non-periodic flag (f, s, m) is an Error that names the flags. Frames are told apart by their
// "ITEM: TIMESTEP" lines; "ITEM: UNITS" / "ITEM: TIME" headers (dump_modify units/time yes) are
// read. A frame with fewer atom lines than its "NUMBER OF ATOMS" is truncated: reading it is an
// Error that says how many atom lines are missing; other frames can still be read (`frame`).
//
// Units: LAMMPS unit styles si (m, kg, s: as is), cgs (cm, g, s, dyne) and micro (um, pg, us,
// pg um/us^2 = 1e-9 N) are converted to SI; any other style is an Error naming it. The factors
// are recorded in meta.lammps.to_si. Numbers are read as written: use
// `dump_modify ID format float %.17g` (the default %g keeps 6 digits).
//
// Pair forces (ReadLammpsPairLocal): a `dump local` of
//     compute P all property/local patom1 patom2
//     compute F all pair/local dist eng force fx fy fz p1 p2 p3 ...
//     dump    D all local N pairs.local c_P[1] c_P[2] c_F[*]
// whose columns LAMMPS 2021 names c_P[1] ... c_F[k]: `columns` gives the meaning of each column
// (patom1 patom2 dist eng force fx fy fz p1 ... p12, "-" for one to skip); empty = the file's own
// column names (hand-written files, or dump_modify colname in newer LAMMPS). What LAMMPS writes
// for pair_style granular (PairGranular::single): fx fy fz = the normal force on patom1 (damping
// included), `force` its magnitude (signed, > 0 repulsive), dist = |x1 - x2|, eng = 0; p1 p2 p3 =
// the tangential force on patom1, p4 its magnitude, p5..p8 rolling, p9 twisting torque, p10 p11
// p12 = x1 - x2 (minimum image). The force on patom1 is (fx, fy, fz) + (p1, p2, p3) when p1..p3
// are given, else (fx, fy, fz).
// Each row becomes a Contact with i < j (ranks of the two ids), shift = the periodic image of j
// nearest to i, n = branch / |branch| with branch = x_j + h*shift - x_i; F_j = the pair force on
// j (= -F on patom1 or F, as the order requires); normal_force = F_j . n (> 0 repulsive),
// tangential = -(F_j - (F_j . n) n) (the tangential force on i, State::contacts' convention), set to 0 when below 1e-12 |F_j| (the round-off left by a
// normal force along LAMMPS's own branch vector, e.g. in a frictionless run). Rows with zero force (pairs inside the cutoff, not touching)
// are skipped; a dist column that disagrees with the positions, unknown ids, a pair given twice
// or a missing timestep are Errors with the line.
//
// Which forces later commands use: an imported LAMMPS state overlaps, so StateContactForces
// (analysis/contact_forces.h) evaluates the contact law at the imported geometry (case 1) and
// ignores the stored contacts; `jampack analyze` still takes the tangential statistics from the
// stored contacts. For pair_style granular hertz/material E eta nu, LAMMPS's normal force is
// 4/3 E* sqrt(R*) delta^3/2 with E* = 1 / ((1-nu^2)/E + (1-nu^2)/E) = E / (2 (1 - nu^2)), the
// same as jampack's Hertz law with G = E / (2 (1 + nu)).
#include "jampack/core/packing.h"

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace jampack {

// Factors that turn one LAMMPS unit style into SI.
struct LammpsUnits {
  std::string style = "si";
  double length = 1.0;            // [m] per length unit
  double mass = 1.0;              // [kg] per mass unit
  double time = 1.0;              // [s] per time unit
  double Velocity() const { return length / time; }
  double Force() const { return mass * length / (time * time); }
  double AngularVelocity() const { return 1.0 / time; }
};
// si, cgs, micro; Error "unit style 'lj' is not supported ..." for anything else.
LammpsUnits LammpsUnitStyle(const std::string& style);

struct LammpsFrameOptions {
  std::optional<std::size_t> frame;  // 0-based index in the file; empty = the last frame
  std::optional<std::string> units;  // unit style; empty = the dump's ITEM: UNITS, else si
};

struct LammpsFrame {
  State state;                      // SI; meta: source {file, format, frame, frames, timestep}, lammps {...}
  std::vector<std::int64_t> ids;    // LAMMPS id of each particle (ascending)
  std::vector<Vec3> force;          // per-particle force [N] (empty without fx fy fz)
  std::int64_t timestep = 0;
  std::size_t frame = 0, frames = 0;  // the frame read, and the frames in the file
  LammpsUnits units;
  std::vector<std::string> notes;   // e.g. a truncated frame other than the one read
};

LammpsFrame ReadLammpsDumpFrame(const std::string& path, const LammpsFrameOptions& options = {});

struct PairLocalSummary {
  std::size_t rows = 0;        // rows of the frame read
  std::size_t contacts = 0;    // contacts stored
  std::size_t skipped = 0;     // rows with zero force
  bool tangential = false;     // p1 p2 p3 were given
  // With per-particle forces in the frame: max_i |F_i(dump) - sum of its contact forces| / the
  // largest contact force (round-off for pair forces alone; NaN without dump forces). Relative
  // to the contact forces, not to F_i: in a packing in force balance F_i is round-off itself.
  double force_mismatch = 0.0;
};

// Replaces frame.state.contacts with the pair forces of `path` at frame.timestep (the frame of
// that timestep; Error if there is none). Forces are converted with frame.units.
PairLocalSummary ReadLammpsPairLocal(const std::string& path, LammpsFrame& frame,
                                     const std::vector<std::string>& columns = {});

}  // namespace jampack
