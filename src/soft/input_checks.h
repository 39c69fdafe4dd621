#pragma once
// Input checks shared by the soft-stage protocols (protocols.cpp, jamming_point.cpp); internal.
#include "jampack/core/packing.h"
#include "jampack/soft/energy.h"

namespace jampack {

// Throws Error (prefixed with `who`) unless the state is valid, non-empty, in an orthorhombic box,
// has a positive packing fraction and (Hertz, when refuse_overlap) no overlap delta/R above
// kMaxHertzOverlap. Returns the input packing fraction.
double CheckProtocolInput(const State& state, const ContactLaw& law, bool refuse_overlap, const char* who);

}  // namespace jampack
