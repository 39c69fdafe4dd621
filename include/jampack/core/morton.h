#pragma once
// Morton (Z-order) codes for the spatial grain orders of the DEM and the soft force loop.
#include <cstdint>

namespace jampack {

// Spreads the low 21 bits of v to every third bit; a cell (x, y, z) has the code
// MortonSpread3(x) | MortonSpread3(y) << 1 | MortonSpread3(z) << 2.
inline std::uint64_t MortonSpread3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

}  // namespace jampack
