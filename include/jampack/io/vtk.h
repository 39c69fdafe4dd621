#pragma once
// VTK XML PolyData output (ASCII, .vtp) of a packing and its contact network, and .pvd
// collections of such files, for ParaView (>= 5) and VisIt. Every file is written atomically.
//
//  particles.vtp  Points = sphere centres wrapped into the box [m], one vertex cell per point;
//                 PointData: radius [m] (Float64), coordination (Int32: contacts of the
//                 particle in the given list), rattler (UInt8 0/1: recursive removal with fewer
//                 than rattler_min_contacts contacts: 4 frictionless, 2 frictional), id (Int64: the particle index 0..N-1), then the caller's
//                 extra arrays (Float64).
//  contacts.vtp   one Line per contact from the wrapped centre x_i to x_i + branch (the periodic
//                 image of j that touches i, so lines may stick out of the box); CellData: force
//                 [N] (normal force magnitude), overlap [m] (R_i + R_j - r; <= 0 for touching
//                 hard spheres), i, j (Int64 particle indices), then the caller's extra arrays.
//  sweep.pvd      a Collection of DataSets (timestep = a value such as the step or phi, file).
//
// Drawing spheres in ParaView: open particles.vtp, apply the Glyph filter with Glyph Type
// Sphere, Orientation Array "No orientation array", Scale Array "radius", Scale Factor 2 (the
// unit sphere source has diameter 1), Glyph Mode "All Points"; colour by coordination or
// rattler. Faster for large N: Representation "Point Gaussian", Scale By Array on, Gaussian
// Radius 1, Scale Array radius (and "Shader Preset" Sphere). Contacts: open contacts.vtp,
// colour by force; the Tube filter with "Vary Radius By Scalar" on force draws force chains.
//
// Extra arrays (NamedArrays, io/formats.h): (name, values) in the order given; a name is letters, digits and '_' and must
// not repeat a built-in or another extra name; values must have one entry per particle (per
// contact) and be finite. Violations throw Error naming the array.
#include "jampack/core/packing.h"
#include "jampack/io/formats.h"
#include "jampack/soft/energy.h"

#include <string>
#include <utility>
#include <vector>

namespace jampack {

// `contacts` (i < j, indices < N) give coordination and rattlers (analysis/contact_forces.h).
void WriteVtkParticles(const Packing& packing, const std::vector<PairContact>& contacts, const std::string& path,
                       const NamedArrays& extra = {}, int rattler_min_contacts = 4);
void WriteVtkContacts(const Packing& packing, const std::vector<PairContact>& contacts, const std::string& path,
                      const NamedArrays& extra = {});

// One dataset of a .pvd collection: its time value and its path relative to the .pvd file.
struct PvdEntry {
  double time = 0.0;
  std::string file;
};
// Entries must have finite times and non-empty file names (Error otherwise, or for none).
void WritePvd(const std::vector<PvdEntry>& entries, const std::string& path);

}  // namespace jampack
