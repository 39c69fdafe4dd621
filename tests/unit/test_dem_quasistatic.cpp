// DEM against the quasi-static stage (issue 6): one frictionless Hertz packing at p = 1 MPa,
// perturbed, then relaxed two ways from the same start — by damped DEM (global damping, e = 0.5)
// and by the energy minimiser — must end at the same pressure within 1 % and the same
// coordination within 0.05. The body is generic in the material, so the frictional comparison
// can reuse it once the frictional quasi-static stage exists.
#include "jampack/analysis/contacts.h"
#include "jampack/core/rng.h"
#include "jampack/dem/dem.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/soft/protocols.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace jampack {
namespace {

constexpr double kR = 1e-4;  // [m]

// A jammed frictionless Hertz packing of n grains at pressure p [Pa] (quasi-static path).
State JammedAt(std::size_t n, double p, std::uint64_t seed) {
  State st = MakeRandomGas(std::vector<double>(n, kR), 0.3, seed);
  HardSphereOptions hs;
  hs.growth_rate = 1e-2;
  hs.target_phi = 0.63;
  hs.jam_pressure = 0.0;
  hs.seed = seed;
  RunHardSphere(hs, st);
  CompressToPressureOptions co;
  co.target_pressure = p;
  CompressToPressure(co, st);
  return st;
}

struct Relaxed {
  double pressure = 0.0, z = 0.0;
};

Relaxed ByMinimiser(Packing p, const ContactLaw& law) {
  MinimizerOptions mo = ProtocolMinimizerDefaults();
  const MinimizerSummary s = Minimize(mo, law, p);
  EXPECT_LT(s.residual, 1e-9) << s.message;
  const ContactNetwork net = FindContacts(p);
  return {s.pressure, net.z_mean};
}

Relaxed ByDem(const State& start, const Material& mat, double* kinetic_ratio) {
  State st;
  st.packing = start.packing;
  DemOptions o;
  o.restitution = 0.5;
  const double dt = 0.1 * RayleighTime(mat, kR);
  o.time_step = dt;
  o.global_damping = 1.0 / (200.0 * dt);  // relaxation time 200 steps
  o.steps = 40000;
  const DemSummary s = RunDem(o, mat, st);
  EXPECT_EQ(s.termination, Termination::kConverged) << s.message;
  *kinetic_ratio = s.kinetic / (s.elastic_normal + s.elastic_tangential);
  const ContactNetwork net = FindContacts(st.packing);
  return {s.pressure, net.z_mean};
}

TEST(DemVsQuasiStatic, FrictionlessRelaxationGivesTheSamePressureAndCoordination) {
  State q = JammedAt(300, 1e6, 7);
  ASSERT_NEAR(q.packing.PackingFraction(), 0.645, 0.02);
  // Perturb every grain by up to 0.2 of the typical overlap (delta/R ~ 1e-3 at 1 MPa).
  Rng rng(11);
  for (Vec3& x : q.packing.position)
    x += 2e-4 * kR * Vec3(rng.Uniform() - 0.5, rng.Uniform() - 0.5, rng.Uniform() - 0.5);
  Material glass;  // G = 29 GPa, nu = 0.2, rho = 2500, frictionless
  ContactLaw law;
  law.material = glass;
  const Relaxed a = ByMinimiser(q.packing, law);
  double kin = 0.0;
  const Relaxed b = ByDem(q, glass, &kin);
  std::printf("  minimiser: p = %.6g Pa, Z = %.4f;  DEM: p = %.6g Pa, Z = %.4f, E_kin/E_el = %.2e\n", a.pressure, a.z,
              b.pressure, b.z, kin);
  EXPECT_LT(kin, 1e-8);  // settled
  EXPECT_NEAR(b.pressure / a.pressure, 1.0, 0.01);
  EXPECT_NEAR(b.z, a.z, 0.05);
  EXPECT_NEAR(a.pressure, 1e6, 0.05e6);
}

}  // namespace
}  // namespace jampack
