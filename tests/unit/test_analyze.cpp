// The library's analysis of one state (analysis/analyze.h) on a compressed simple-cubic
// lattice, where every number is analytic: 6 Hertz contacts per grain of overlap
// delta = 2R - a, each carrying F = (4/3) E* sqrt(R/2) delta^(3/2); the virial pressure
// p = F / a^2; no rattlers; Z = 6 for every grain; the bond order of the simple-cubic lattice
// (Q4 = 0.76376, Q6 = 0.35355, Steinhardt et al. 1983); one participation, P(f) a single bin.
#include "jampack/analysis/analyze.h"
#include "jampack/core/error.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace jampack;

namespace {

State SimpleCubic(int k, double a, double r) {
  State s;
  s.packing.box = Box::Cubic(k * a);
  for (int x = 0; x < k; ++x)
    for (int y = 0; y < k; ++y)
      for (int z = 0; z < k; ++z) {
        s.packing.radius.push_back(r);
        s.packing.position.push_back(Vec3((x + 0.5) * a, (y + 0.5) * a, (z + 0.5) * a));
      }
  return s;
}

}  // namespace

TEST(Analyze, SimpleCubicLatticeIsAnalytic) {
  const int k = 6;
  const double r = 1e-4, a = 2 * r * (1 - 1e-3), delta = 2 * r - a;
  const State s = SimpleCubic(k, a, r);
  const std::size_t n = s.packing.size();
  ContactLaw law;  // Hertz, glass
  const double e_star = EffectiveYoungModulus(law.material);
  const double f = 4.0 / 3.0 * e_star * std::sqrt(r / 2) * std::pow(delta, 1.5);
  AnalysisOptions o;
  o.sk_options.grid = 16;  // a small FFT grid: S(k) is not what this test checks
  const AnalysisResult res = AnalyzeState(s, law, o);
  const nlohmann::json& j = res.summary;
  EXPECT_EQ(j["n"], n);
  EXPECT_EQ(j["contacts"], 3 * n);
  EXPECT_DOUBLE_EQ(j["z_mean"].get<double>(), 6.0);
  EXPECT_EQ(j["rattler_fraction"].get<double>(), 0.0);
  EXPECT_NEAR(j["pressure_pa"].get<double>() / (f / (a * a)), 1.0, 1e-12);
  // Balanced by symmetry up to the round-off of delta = 2R - a: eps a / delta ~ 1e-13 per contact.
  EXPECT_LT(j["residual_force"].get<double>(), 1e-10);
  EXPECT_FALSE(j["frictional"].get<bool>());
  EXPECT_NEAR(j["forces"]["normal"]["mean_n"].get<double>() / f, 1.0, 1e-12);
  EXPECT_NEAR(j["forces"]["normal"]["participation"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(j["order"]["q4"].get<double>(), 0.763763, 1e-6);
  EXPECT_NEAR(j["order"]["q6"].get<double>(), 0.353553, 1e-6);
  EXPECT_DOUBLE_EQ(j["coordination_distribution"]["6"].get<double>(), 1.0);
  EXPECT_NEAR(j["gr"]["contact_peak"]["r_m"].get<double>() / a, 1.0, 0.01);
  EXPECT_EQ(j["options"]["axis"], "z");
  EXPECT_EQ(j["options"]["sk_window"], "cic");
  // The per-contact table: 3N rows, each with overlap delta and force F.
  const AnalysisTable* contacts = nullptr;
  for (const AnalysisTable& t : res.tables)
    if (t.file == "contacts.csv") contacts = &t;
  ASSERT_NE(contacts, nullptr);
  ASSERT_EQ(contacts->rows.size(), 3 * n);
  for (const auto& row : contacts->rows) {
    EXPECT_NEAR(row[5] / delta, 1.0, 1e-9);
    EXPECT_NEAR(row[6] / f, 1.0, 1e-9);
    EXPECT_NEAR(std::hypot(row[2], row[3], row[4]) / a, 1.0, 1e-12);
  }
  for (const AnalysisTable& t : res.tables)
    for (const auto& row : t.rows) EXPECT_EQ(row.size(), t.columns.size()) << t.file;
}

TEST(Analyze, HardSphereStateGetsItsStructureOnlyAndExplicitForcesFail) {
  const double r = 1e-4, a = 2.1 * r;  // apart: no overlap, no stored forces
  const State s = SimpleCubic(4, a, r);
  AnalysisOptions o;
  o.sk_options.grid = 16;
  const AnalysisResult res = AnalyzeState(s, ContactLaw(), o);
  EXPECT_FALSE(res.summary["has_forces"].get<bool>());
  EXPECT_FALSE(res.summary.contains("forces"));
  EXPECT_TRUE(res.summary.contains("gr") && res.summary.contains("order"));
  o.forces = true;
  try {
    AnalyzeState(s, ContactLaw(), o);
    ADD_FAILURE() << "no error for --forces of a hard-sphere state";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no contact forces under the hertz"), std::string::npos) << e.what();
  }
  o.bond_cutoff = -1;
  EXPECT_THROW(AnalyzeState(s, ContactLaw(), o), Error);
}
