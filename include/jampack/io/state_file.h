#pragma once
// The native state file (".jpk"): a versioned text format that round-trips a State bit-exactly
// (every double written as a C99 hexadecimal float). Layout:
//   jampack-state 2
//   meta <one-line JSON: program, version, command, options, seed, stage summaries>
//   law none | law <hertz|harmonic> <G nu density mu epsilon alpha: 6 hexfloats>  (State::law)
//   box <9 hexfloats, row-major h>
//   particles <N> <columns...>      e.g. "radius x y z [vx vy vz] [wx wy wz] [rx ry rz]"
//   <N lines>
//   contacts <M> i j sx sy sz fn tx ty tz
//   <M lines>
//   end
// SI units (m, m/s, rad/s, rad, N, Pa, kg/m^3, J). The final "end" line detects truncated files.
// Version 1 files (no law line) are still read, with State::law empty.
#include "jampack/core/packing.h"

#include <string>

namespace jampack {
inline constexpr int kStateFormatVersion = 2;
void WriteStateFile(const State& state, const std::string& path);  // atomic
State ReadStateFile(const std::string& path);  // throws Error "path:line: what is wrong"
}  // namespace jampack
