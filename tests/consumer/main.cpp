// Uses the installed jampack library from another CMake project and checks one number that
// physics fixes: two Hertz spheres pressed together by delta carry F_n = (4/3) E* sqrt(R*)
// delta^(3/2) (physics.md §1), computed here by the library's frictional stage (FrictionalForces)
// and by its reference energy loop (ComputeEnergy). Then the library's analysis of a state
// (AnalyzeState, analysis/analyze.h) of the same pair in a state file round trip with its typed
// law (State::law): the virial pressure F_n |d| / (3 V) and one contact. Exit 0 only if all
// match to 1e-14.
#include "jampack/analysis/analyze.h"
#include "jampack/contact/material.h"
#include "jampack/io/state_file.h"
#include "jampack/core/packing.h"
#include "jampack/neighbor/verlet_list.h"
#include "jampack/soft/energy.h"
#include "jampack/soft/frictional.h"
#include "jampack/version.h"

#include <cmath>
#include <cstdio>

int main() {
  using namespace jampack;
  const double R = 1e-4, delta = 1e-7;  // [m]
  State st;
  st.packing.box = Box::Cubic(1e-3);
  st.packing.radius = {R, R};
  st.packing.position = {Vec3(4e-4, 5e-4, 5e-4), Vec3(4e-4 + 2 * R - delta, 5e-4, 5e-4)};
  FrictionalOptions fo;  // glass: G = 29 GPa, nu = 0.2
  const FrictionalReport rep = FrictionalForces(fo, st);
  const double e_star = EffectiveYoungModulus(fo.material);
  // The overlap the stored positions hold (both subtractions exact by Sterbenz's lemma).
  const double d = st.packing.position[1].x() - st.packing.position[0].x(), overlap = 2 * R - d;
  const double exact = 4.0 / 3.0 * e_star * std::sqrt(R / 2) * std::pow(overlap, 1.5);
  ContactLaw law;
  law.material = fo.material;
  VerletList list(0.5 * R);
  list.Build(st.packing);
  const EnergyResult e = ComputeEnergy(st.packing, law, list);
  const double f_frictional = rep.mean_normal_force, f_energy = e.force[0].norm();
  std::printf("jampack %s: F_n frictional stage %.17g N, energy loop %.17g N, exact %.17g N\n", kVersion,
              f_frictional, f_energy, exact);
  // The state file keeps the law; the analysis of the read-back state under it.
  st.law = law;
  const std::string path = "consumer_pair.jpk";
  WriteStateFile(st, path);
  const State back = ReadStateFile(path);
  AnalysisOptions ao;
  ao.forces = true;
  const AnalysisResult a = AnalyzeState(back, *back.law, ao);
  const double p = a.summary["pressure_pa"].get<double>(), p_exact = exact * d / (3 * 1e-9);
  std::printf("AnalyzeState: %d contact(s), p = %.17g Pa, exact %.17g Pa\n", a.summary["contacts"].get<int>(), p, p_exact);
  const bool ok = rep.contacts == 1 && std::abs(f_frictional / exact - 1) < 1e-14 && std::abs(f_energy / exact - 1) < 1e-14 &&
                  back.law && *back.law == law && a.summary["contacts"].get<int>() == 1 && std::abs(p / p_exact - 1) < 1e-14;
  std::puts(ok ? "ok" : "FAIL");
  return ok ? 0 : 1;
}
