#pragma once
// Shared by the frictionless (moduli.cpp) and frictional (frictional_stiffness.cpp) moduli.
#include "jampack/stiffness/moduli.h"

#include <string>
#include <vector>

namespace jampack {

// From s.c_affine and s.c_relaxed: the isotropic averages, shear components, G/K, rigidity
// (Mandel eigenvalues), the EMT line (Hertz, phi > 0, p > 0) and the one-line message, with
// `notes` appended. s.frictional chooses the wording of the stability clause.
void FinishModuliSummary(const ModuliOptions& options, double phi, const std::vector<std::string>& notes,
                         ModuliSummary& s);

}  // namespace jampack
