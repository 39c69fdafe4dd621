// Input limits (core/limits.h) at the library level: what used to crash, hang or pass for a
// result is refused with an Error, or ends as a failure (issue 17; the CLI side is
// tests/scripts/fault_suite.sh).
#include "jampack/core/limits.h"

#include "jampack/core/error.h"
#include "jampack/core/size_distribution.h"
#include "jampack/dem/dem.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/io/state_file.h"
#include "support/expect_error.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

namespace jampack {
namespace {

using testing_support::ExpectThrowWith;

TEST(Limits, SizeDistributionRefusesAbsurdRadiiAndRatios) {
  std::string why;
  SizeDistribution d;
  d.radius = 1e-300;  // r^3 underflows: crashed the random gas
  EXPECT_FALSE(d.IsValid(&why));
  EXPECT_NE(why.find("radius"), std::string::npos) << why;
  d.radius = 1e300;
  EXPECT_FALSE(d.IsValid(&why));
  d.radius = 1e-4;
  EXPECT_TRUE(d.IsValid(&why)) << why;
  ExpectThrowWith([] { SizeDistribution::Parse("bi:0.5:1e6", 1e-4); }, "size ratio");  // hung
  EXPECT_NO_THROW(SizeDistribution::Parse("bi:0.5:100", 1e-4));
  ExpectThrowWith([] { SizeDistribution::Parse("uniform:0.57", 1e-4); }, "size ratio");
  EXPECT_NO_THROW(SizeDistribution::Parse("uniform:0.5", 1e-4));
  ExpectThrowWith([] { SizeDistribution::Parse("gauss:0.33", 1e-4); }, "size ratio");
  SizeDistribution list;
  list.kind = SizeDistribution::Kind::kList;
  list.radii = {1e-4, 1e-12};
  EXPECT_FALSE(list.IsValid(&why));
  EXPECT_NE(why.find("size ratio"), std::string::npos) << why;
}

TEST(Limits, RandomGasRefusesRadiiOutOfRange) {
  ExpectThrowWith([] { MakeRandomGas(std::vector<double>(50, 1e-300), 0.3, 1); }, "must be in");
  ExpectThrowWith([] { MakeRandomGas(std::vector<double>(50, 1e300), 0.3, 1); }, "must be in");
  EXPECT_NO_THROW(MakeRandomGas(std::vector<double>(50, limits::kMinRadius), 0.2, 1));
  EXPECT_NO_THROW(MakeRandomGas(std::vector<double>(50, limits::kMaxRadius), 0.2, 1));
}

TEST(Limits, HardSphereOptionsRefuseRatesAndPressuresItCannotHonour) {
  std::string why;
  HardSphereOptions o;
  for (double rate : {1.0, 3.0, 10.0, 1e6}) {  // "converged" at phi 0.46 ... or looped forever
    o.growth_rate = rate;
    EXPECT_FALSE(o.IsValid(&why)) << rate;
  }
  o.growth_rate = limits::kMaxGrowthRate;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.jam_pressure = 1e20;  // below the round-off of the gaps: never reached
  EXPECT_FALSE(o.IsValid(&why));
}

TEST(Limits, HardSphereRefusesSizeRatioAboveTheLimit) {
  std::vector<double> radii(60, 1e-4);
  radii[7] = 1e-12;  // one tiny sphere hung the run
  State st = MakeRandomGas(radii, 0.2, 1);
  HardSphereOptions o;
  ExpectThrowWith([&] { RunHardSphere(o, st); }, "size ratio");
}

TEST(Limits, LocalJamWithoutRigidNetworkIsAFailure) {
  // Rate 0.1 at N = 100: the pressure passes 1e12 in a few jammed clusters inside a gas.
  State st = MakeRandomGas(std::vector<double>(100, 1e-4), 0.2, 1);
  HardSphereOptions o;
  o.growth_rate = 0.1;
  o.seed = 1;
  const HardSphereSummary s = RunHardSphere(o, st);
  EXPECT_EQ(s.nonrattlers, 0u);
  EXPECT_EQ(s.termination, Termination::kFailure) << s.message;
  EXPECT_NE(s.message.find("rigid contact network"), std::string::npos) << s.message;
  // The default rate still jams with a network and converges.
  State ok = MakeRandomGas(std::vector<double>(100, 1e-4), 0.2, 1);
  HardSphereOptions d;
  const HardSphereSummary sd = RunHardSphere(d, ok);
  EXPECT_EQ(sd.termination, Termination::kConverged) << sd.message;
  EXPECT_GT(sd.nonrattlers, 0u);
}

TEST(Limits, StateReaderRefusesPhysicallyImpossibleStates) {
  State st = MakeRandomGas(std::vector<double>(20, 1e-4), 0.3, 1);
  const std::string good = ::testing::TempDir() + "limits_good.jpk";
  WriteStateFile(st, good);
  std::ifstream in(good);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  // Line 11 is particle 5 (magic, meta, law, box, particles header, then particles 0, 1, ...).
  auto corrupt = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::vector<std::string> c = lines;
    const std::size_t at = c[10].find(from);
    EXPECT_NE(at, std::string::npos) << c[10];
    c[10].replace(at, from.size(), to);
    const std::string path = ::testing::TempDir() + name;
    std::ofstream out(path);
    for (const auto& l : c) out << l << "\n";
    return path;
  };
  const std::string phi = corrupt("limits_phi.jpk", "p-14 ", "p-4 ");
  ExpectThrowWith([&] { ReadStateFile(phi); }, phi + ":11: physically impossible state");
  const std::string big = corrupt("limits_big.jpk", "p-14 ", "p+60 ");
  ExpectThrowWith([&] { ReadStateFile(big); }, big + ":11: particle 5: radius");
  EXPECT_NO_THROW(ReadStateFile(good));
}

TEST(Limits, DemBlowUpIsAFailure) {
  // The jammed glass packing (N = 300, 100 kPa) at 10 x the Rayleigh time, forced through
  // allow_unstable: the kinetic energy grows by 1e13 and the run used to "converge".
  const State input = ReadStateFile(std::string(JAMPACK_SOURCE_DIR) + "/data/glass_n300_p1e5.jpk");
  Material mat;
  DemOptions o;
  o.steps = 300;
  o.time_step = 10.0 * RayleighTime(mat, input.packing.MinRadius());
  o.allow_unstable = true;
  State st = input;
  const DemSummary s = RunDem(o, mat, st);
  EXPECT_EQ(s.termination, Termination::kFailure) << s.message;
  EXPECT_NE(s.message.find("blew up"), std::string::npos) << s.message;
  // The same run at the automatic time step keeps its energy and converges.
  DemOptions d;
  d.steps = 300;
  State ok = input;
  const DemSummary sd = RunDem(d, mat, ok);
  EXPECT_EQ(sd.termination, Termination::kConverged) << sd.message;
}

}  // namespace
}  // namespace jampack
