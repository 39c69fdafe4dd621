#pragma once
// A jammed soft (Hertz, default ContactLaw) packing of n equal spheres of radius R [m]: random
// placement at phi = 0.55, relaxed below jamming, then compressed to `pressure` [Pa] (as in
// test_protocols.cpp). The test fails if a stage does not converge or the state is not in force
// balance to the round-off floor.
#include "jampack/core/rng.h"
#include "jampack/soft/minimizer.h"
#include "jampack/soft/protocols.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>

namespace jampack::testing_support {

inline State SoftJammed(std::size_t n, std::uint64_t seed, double pressure, double R) {
  State st;
  Packing& p = st.packing;
  const double L = std::cbrt(n * 4.0 / 3.0 * M_PI * R * R * R / 0.55);
  p.box = Box::Cubic(L);
  Rng rng(seed);
  for (std::size_t i = 0; i < n; ++i) {
    p.radius.push_back(R);
    p.position.push_back(Vec3(rng.Uniform(0, L), rng.Uniform(0, L), rng.Uniform(0, L)));
  }
  const MinimizerSummary m = Minimize(ProtocolMinimizerDefaults(), ContactLaw{}, p);
  EXPECT_EQ(m.termination, Termination::kConverged) << m.message;
  CompressToPressureOptions o;
  o.target_pressure = pressure;
  o.max_step = 0.01;
  o.relative_tolerance = 1e-3;
  const CompressionSummary s = CompressToPressure(o, st);
  EXPECT_EQ(s.termination, Termination::kConverged) << s.message;
  // Force balance to the round-off floor (eps L k_max / <F_n> ~ 1e-10 at N = 100, p = 1e4 Pa;
  // minimizer.h accepts twice the floor estimate).
  EXPECT_LT(s.residual, 3e-10);
  std::printf("  jammed N = %zu seed %llu: phi %.6f p %.6g Pa Z' %.3f rattlers %.3f residual %.2g\n", n,
              static_cast<unsigned long long>(seed), s.phi, s.pressure, s.z_nonrattler, s.rattler_fraction, s.residual);
  return st;
}

}  // namespace jampack::testing_support
