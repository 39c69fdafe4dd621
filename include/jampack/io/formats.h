#pragma once
// Exchange formats for other tools. All writers are atomic; all readers validate and throw
// jampack::Error with "path:line: what is wrong".
//  - extended XYZ (OVITO, ASE): Lattice="..." Properties=species:S:1:pos:R:3:radius:R:1 ...
//  - LAMMPS data, atom_style sphere: "id type diameter density x y z"; positions in metres.
//  - plain table "x y z r" (one sphere a line, '#' comments; box from a "# box Lx Ly Lz" comment
//    or given by the caller).
//  - LAMMPS text dump, one frame (OVITO, LAMMPS read_dump): "ITEM: ATOMS id type radius x y z
//    coordination rattler ...", orthorhombic box as "ITEM: BOX BOUNDS pp pp pp" 0..L, positions
//    wrapped into the box, ids 1..N in particle order, type 1. OVITO maps the columns id, type,
//    radius and x y z to Particle Identifier, Particle Type, Radius and Position by name.
#include "jampack/core/packing.h"
#include "jampack/soft/energy.h"

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace jampack {

enum class FileFormat { kNative, kExtendedXyz, kLammpsData, kXyzrTable, kLammpsDump };
// From the extension: .jpk native, .xyz extended XYZ, .data/.lmp LAMMPS data, .txt/.dat/.xyzr
// table, .dump/.lammpstrj LAMMPS dump.
FileFormat FormatFromPath(const std::string& path);
std::string FormatName(FileFormat f);
// "native", "xyz", "lammps-data", "xyzr", "lammps-dump"
FileFormat ParseFormatName(const std::string& name);

// Named per-item scalar arrays a caller adds to an output (VTK arrays, LAMMPS dump columns).
using NamedArrays = std::vector<std::pair<std::string, std::vector<double>>>;
// Checks the extra arrays of an output with `count` items (particles or contacts): names
// (letters, digits, '_', not in `reserved`, not repeated), sizes and finite values. Error
// "cannot write PATH: array 'NAME' ..." otherwise.
void CheckNamedArrays(const NamedArrays& arrays, std::size_t count, const char* items,
                      const std::vector<std::string>& reserved, const std::string& path);

// density_kg_m3 is written as the per-atom density column in LAMMPS data (default glass 2500).
void WriteExtendedXyz(const State& state, const std::string& path);
void WriteLammpsData(const State& state, const std::string& path, double density_kg_m3 = 2500.0);
State ReadLammpsData(const std::string& path);
State ReadExtendedXyz(const std::string& path);
State ReadXyzrTable(const std::string& path, std::optional<Vec3> box_lengths = std::nullopt);
// A radii file [m]: one radius per line, '#' starts a comment, blank lines skipped; each in
// [limits::kMinRadius, kMaxRadius]. Error "path:line: ..." otherwise, or if there is none.
std::vector<double> ReadRadiiFile(const std::string& path);

// LAMMPS dump: coordination (contacts per particle) and rattler (0/1, recursive, < 4 contacts)
// columns from `contacts` (e.g. StateContactForces, analysis/contact_forces.h), then the extra
// columns. Orthorhombic boxes only. WriteState(..., kLammpsDump) passes the geometric contacts
// (GeometricContacts: FindContacts with the default tolerance, any overlap counts), so that no
// contact law is needed.
void WriteLammpsDump(const State& state, const std::string& path, const std::vector<PairContact>& contacts,
                     const NamedArrays& extra = {}, std::int64_t timestep = 0);
// Reads one frame: columns id, x y z (or xu yu zu), radius (or diameter) by name, others
// ignored; "BOX BOUNDS pp pp pp" (periodic, orthorhombic). Particles in the order of their ids,
// positions relative to the lower bounds. The timestep goes to meta["timestep"].
State ReadLammpsDump(const std::string& path);

// Reads any supported file (format from the extension, or the native magic line).
State ReadAnyState(const std::string& path);
void WriteState(const State& state, const std::string& path, FileFormat format);

}  // namespace jampack
