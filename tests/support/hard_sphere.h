#pragma once
// A Lubachevsky-Stillinger packing of n equal spheres (radius R [m]) from a gas at phi = 0.3,
// run to the engine's jamming criterion (the test fails if it does not converge).
#include "jampack/hard/lubachevsky_stillinger.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace jampack::testing_support {

inline State LsJammed(std::size_t n, std::uint64_t seed, double R) {
  State st = MakeRandomGas(std::vector<double>(n, R), 0.3, seed);
  HardSphereOptions o;
  o.seed = seed;
  const HardSphereSummary s = RunHardSphere(o, st);
  EXPECT_EQ(s.termination, Termination::kConverged) << s.message;
  return st;
}

}  // namespace jampack::testing_support
