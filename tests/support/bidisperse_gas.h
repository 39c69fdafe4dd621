#pragma once
// n random grains (radii 1.2 R and R, alternating) placed at phi = 0.55 in a cubic box and
// relaxed frictionlessly below jamming (Minimize with the protocol defaults, Hertz glass): the
// gas the frictional tests start from. The minimiser's summary is returned in *relaxation so that
// each test asserts what it needs of it.
#include "jampack/core/rng.h"
#include "jampack/soft/minimizer.h"
#include "jampack/soft/protocols.h"

#include <cmath>
#include <cstdint>

namespace jampack::testing_support {

inline State BidisperseGas(std::uint64_t seed, int n, double R, MinimizerSummary* relaxation) {
  State st;
  Packing& p = st.packing;
  double vs = 0.0;
  for (int i = 0; i < n; ++i) {
    p.radius.push_back(R * (i % 2 ? 1.0 : 1.2));
    vs += 4.0 / 3.0 * M_PI * std::pow(p.radius.back(), 3);
  }
  const double L = std::cbrt(vs / 0.55);
  p.box = Box::Cubic(L);
  Rng rng(seed);
  for (int i = 0; i < n; ++i) p.position.push_back(Vec3(rng.Uniform(0, L), rng.Uniform(0, L), rng.Uniform(0, L)));
  *relaxation = Minimize(ProtocolMinimizerDefaults(), ContactLaw{}, p);
  return st;
}

}  // namespace jampack::testing_support
