#pragma once
// Shared by the stiffness module's sources (moduli.cpp, frictional_stiffness.cpp, modes.cpp).
#include "jampack/stiffness/modes.h"
#include "jampack/stiffness/moduli.h"

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace jampack {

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

// The spectral core of modes.h: the min(k, s.dofs - 3) lowest eigenvalues of the symmetric
// matrix `upper` (upper triangle stored, s.dofs rows) beyond the three rigid translations, which
// are its null vectors and sit at stride i + (0, 1, 2) of every particle i (stride 3:
// translations only; 6: translations and R theta). Fills s's spectrum (mean_diagonal, sigma,
// zero_threshold, eigenvalues, zero/negative counts, jammed), solver figures, factor and eigen
// times, termination and message (the frictionless wording: callers may reword it).
// With `reuse` (a factor of this same matrix with one grain pinned, checked entry for entry), the
// shift-invert operator is P H^+ P from that factor, sigma = 0, and no factorisation is made.
void LowestModesOfMatrix(const LowestModesOptions& options, const SparseMatrix& upper, int stride,
                         LowestModesSummary& s, const PinnedFactor* reuse = nullptr);

// The PinnedFactor of a moduli solve: `chol` (positive definite) of `upper`, whose unknowns are
// `stride` per kept grain (the non-rattlers in index order) with the translations of grain
// `pinned` left out.
std::unique_ptr<PinnedFactor> KeepPinnedFactor(SparseCholesky chol, SparseMatrix upper,
                                               const std::vector<char>& rattler, std::size_t pinned, int stride);

}  // namespace jampack
