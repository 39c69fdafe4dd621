#pragma once
// Test lattices shared by the unit tests (analytic oracles).
#include "jampack/core/packing.h"

#include <cmath>

namespace jampack::testing_support {

// Lattice constant at which FCC spheres of radius R touch: nearest-neighbour distance a/sqrt 2 = 2R.
inline double FccTouching(double R) { return 2.0 * std::sqrt(2.0) * R; }

// Face-centred cubic crystal: cells^3 cubic cells of lattice constant a [m] in a cubic periodic
// box, 4 spheres of radius R [m] per cell (basis 0, (0,½,½), (½,0,½), (½,½,0)), every site shifted
// by `offset` a along each axis (default a/4, so that no sphere sits on the box faces).
inline Packing Fcc(int cells, double a, double R, double offset = 0.25) {
  Packing p;
  p.box = Box::Cubic(cells * a);
  const Vec3 basis[4] = {Vec3(0, 0, 0), Vec3(0, 0.5, 0.5), Vec3(0.5, 0, 0.5), Vec3(0.5, 0.5, 0)};
  const Vec3 shift(offset, offset, offset);
  for (int x = 0; x < cells; ++x)
    for (int y = 0; y < cells; ++y)
      for (int z = 0; z < cells; ++z)
        for (const Vec3& b : basis) {
          p.position.push_back(a * (Vec3(x, y, z) + b + shift));
          p.radius.push_back(R);
        }
  return p;
}

// Simple cubic crystal: cells^3 spheres of radius R [m] on a lattice of constant a [m] in a
// cubic periodic box, at the cell centres.
inline Packing SimpleCubic(int cells, double a, double R) {
  Packing p;
  p.box = Box::Cubic(cells * a);
  for (int x = 0; x < cells; ++x)
    for (int y = 0; y < cells; ++y)
      for (int z = 0; z < cells; ++z) {
        p.position.push_back(a * Vec3(x + 0.5, y + 0.5, z + 0.5));
        p.radius.push_back(R);
      }
  return p;
}

// The same as a State (no velocities or contacts).
inline State FccState(int cells, double a, double R) {
  State st;
  st.packing = Fcc(cells, a, R);
  return st;
}

}  // namespace jampack::testing_support
