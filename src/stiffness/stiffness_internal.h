#pragma once
// Shared by the stiffness module's sources (moduli.cpp, frictional_stiffness.cpp, modes.cpp).
#include "jampack/stiffness/moduli.h"

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

namespace jampack {

using Clock = std::chrono::steady_clock;
// Wall seconds since t0.
inline double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
// printf-formatted number.
inline std::string Fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// From s.c_affine and s.c_relaxed: the isotropic averages, shear components, G/K, rigidity
// (Mandel eigenvalues), the EMT line (Hertz, phi > 0, p > 0) and the one-line message, with
// `notes` appended. s.frictional chooses the wording of the stability clause.
void FinishModuliSummary(const ModuliOptions& options, double phi, const std::vector<std::string>& notes,
                         ModuliSummary& s);

}  // namespace jampack
