// jampack moduli: elastic moduli of a packing from its stiffness matrix (affine and relaxed
// C_ijkl, K, G, shear components, G/K, EMT, rigidity), and for frictionless packings the lowest
// Hessian eigenvalues with the zero-mode count (a jamming certificate). See stiffness/moduli.h,
// stiffness/frictional_stiffness.h and stiffness/modes.h.
#include "commands.h"
#include "soft_options.h"
#include "common.h"
#include "jampack/analysis/contact_forces.h"
#include "jampack/core/error.h"
#include "jampack/io/formats.h"
#include "jampack/io/atomic_file.h"
#include "jampack/stiffness/modes.h"
#include "jampack/stiffness/frictional_stiffness.h"
#include "jampack/stiffness/moduli.h"
#include "jampack/stiffness/jamming_verdict.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

namespace jampack::app {
namespace {

struct ModuliArgs {
  std::string input;
  bool json = false;
  bool force = false;
  double max_residual = 1e-6;
  StateLawArgs law;  // --law, --shear-modulus, --poisson, --epsilon (default: the file's)
  std::string solver = "cholmod";
  int min_contacts = -1;  // -1: 4 (frictionless) or 2 (frictional)
  double friction = 0.0;   // Coulomb mu (with friction_given); else the file's for a frictional state
  bool friction_given = false;
  double regularization = 1e-10;
  double rigidity_tolerance = 1e-6;
  int modes = 20;  // lowest Hessian eigenvalues (stiffness/modes.h); 0 = off
  std::string dos;         // vibrational density of states table (CSV), "" = off
  double density = 2500.0; // grain density for the masses [kg/m^3]
  int dos_bins = 100;
};

void PrintModes(const LowestModesSummary& m) {
  std::printf("\nlowest modes     %zu eigenvalues of %s beyond the 3 translations (%zu dofs, rattlers %s)\n",
              m.eigenvalues.size(), m.network.rfind("frictional", 0) == 0 ? m.network.c_str() : "H", m.dofs,
              m.rattlers.c_str());
  for (std::size_t i = 0; i < m.eigenvalues.size(); ++i) {
    if (i % 5 == 0) std::printf("  [N/m]  ");
    std::printf(" %13.6e", m.eigenvalues[i]);
    if (i % 5 == 4 || i + 1 == m.eigenvalues.size()) std::printf("\n");
  }
  std::printf("zero modes       %s%zu beyond the translations (|lambda| <= %.3g N/m = %.0e of the mean diagonal), "
              "%zu negative\n",
              m.zero_modes_lower_bound ? ">= " : "", m.zero_modes, m.zero_threshold,
              m.mean_diagonal > 0.0 ? m.zero_threshold / m.mean_diagonal : 0.0, m.negative_modes);
  std::printf("certificate      %s\n", m.message.c_str());
  const std::string factor =
      m.factor_reused ? "the moduli's factorisation reused" : Fmt("factorisation %.3g s", m.factor_seconds);
  std::printf("modes time       %s, Lanczos %.3g s (%ld solves), total %.3g s\n", factor.c_str(), m.eigen_seconds,
              m.operations, m.wall_seconds);
}

void PrintText(const std::string& file, const std::string& law, const ModuliSummary& s) {
  auto row = [](const char* name, double aff, double rel, const std::string& emt) {
    std::printf("%-16s %14.6g %14.6g %14s\n", name, aff, rel, emt.c_str());
  };
  auto matrix = [](const char* title, const Matrix6& m) {
    std::printf("%s\n", title);
    for (int r = 0; r < 6; ++r) {
      std::printf("  ");
      for (int c = 0; c < 6; ++c) std::printf(" %13.5e", m(r, c));
      std::printf("\n");
    }
  };
  std::printf("file             %s\n", file.c_str());
  std::printf("law              %s\n", law.c_str());
  std::printf("particles        %zu (%zu rattlers removed, particle %zu pinned)\n", s.n, s.n_rattlers, s.pinned);
  std::printf("contacts         %zu (%zu among non-rattlers, Z' = %.4f)\n", s.contacts, s.contacts_nonrattler,
              s.z_nonrattler);
  std::printf("phi              %.9f\n", s.phi);
  std::printf("pressure         %.6g Pa (residual force %.2e, largest removed force %.2e of <F_n>)\n", s.pressure,
              s.residual, s.removed_force);
  if (s.frictional) {
    std::printf("friction         mu = %.6g; %zu of %zu kept contacts sliding; %s; %zu free spin(s) pinned\n",
                s.friction, s.sliding, s.contacts_nonrattler,
                s.rotations ? "rotations included (6 dofs per grain)" : "no rotations (mu = 0)", s.free_spins);
    if (s.rotations)
      std::printf("isostaticity     Z' = %.4f against Z_iso^m = 4 + 2 N_m / (3 N') = %.4f (sliding contacts counted as "
                  "fully mobilised)\n", s.z_nonrattler, s.z_iso_generalised);
    std::printf("solver           %s; %zu dofs, nnz(K) %lld, |Xi - K x|/|Xi| %.1e; %s\n", s.solver.c_str(), s.dofs,
                static_cast<long long>(s.hessian_nonzeros), s.solve_residual,
                s.positive_definite ? "stable (symmetric part of K positive definite)"
                                    : "NOT certified stable (symmetric part of K not positive definite)");
  } else {
    std::printf("solver           %s; %zu dofs, nnz(H) %lld, nnz(L) %.4g; %s\n", s.solver.c_str(), s.dofs,
                static_cast<long long>(s.hessian_nonzeros), s.factor.factor_nonzeros,
                s.positive_definite ? "positive definite" : "NOT positive definite");
  }
  if (s.regularized) std::printf("                 REGULARISED: solved with H + %.3g N/m I\n", s.shift);
  std::printf("\n%-16s %14s %14s %14s\n", "[Pa]", "affine", "relaxed", "EMT");
  const std::string na = "-";
  row("K", s.bulk_affine, s.bulk, s.emt_available ? Fmt("%.6g", s.bulk_emt) : na);
  row("G", s.shear_affine, s.shear, s.emt_available ? Fmt("%.6g", s.shear_emt) : na);
  if (s.emt_available) std::printf("%-16s %14s %14s %14.6g\n", "G (EMT no-slip)", "", "", s.shear_emt_noslip);
  std::printf("%-16s %14.6g %14.6g %14s\n", "G/K", s.g_over_k_affine, s.g_over_k, s.emt_available ? "0.6" : "-");
  const ShearComponents& a = s.shear_components_affine;
  const ShearComponents& r = s.shear_components;
  row("C44 (yz)", a.yz, r.yz, "");
  row("C55 (xz)", a.xz, r.xz, "");
  row("C66 (xy)", a.xy, r.xy, "");
  row("(C11+C22-2C12)/4", a.xx_yy, r.xx_yy, "");
  row("(C22+C33-2C23)/4", a.yy_zz, r.yy_zz, "");
  row("(C11+C33-2C13)/4", a.xx_zz, r.xx_zz, "");
  std::printf("\n");
  matrix("C relaxed [Pa] (Voigt xx yy zz yz xz xy; stress-strain coefficients, tension positive)", s.c_relaxed);
  matrix("C affine [Pa] (Born + pre-stress)", s.c_affine);
  std::printf("\nverdict          %s (smallest / largest eigenvalue of C, Mandel form: %.4g / %.4g Pa)\n",
              s.rigid ? "RIGID" : "NOT RIGID", s.min_eigenvalue, s.max_eigenvalue);
  std::printf("note             %s\n", s.message.c_str());
  std::printf("time             assembly %.3g s, factorisation %.3g s, solve %.3g s, total %.3g s\n",
              s.assembly_seconds, s.factor_seconds, s.solve_seconds, s.wall_seconds);
}

void RunModuli(const ModuliArgs& a) {
  ModuliOptions o;
  o.solver = SolverFromName(a.solver);
  o.max_residual = a.max_residual;
  o.min_contacts = a.min_contacts >= 0 ? a.min_contacts : 4;
  o.regularization = a.regularization;
  o.rigidity_tolerance = a.rigidity_tolerance;
  o.require_equilibrium = false;  // checked by ComputeStateModuli, with the command-line wording
  StateModuliRequest request;
  request.options = o;
  request.min_contacts = a.min_contacts;
  request.force = a.force;
  request.friction_given = a.friction_given;
  request.friction = a.friction;
  request.keep_factor = a.modes > 0;  // the modes reuse the moduli's factorisation
  {
    std::string why;  // before reading the input
    if (!request.IsValid(&why)) throw Error(why);
  }
  const LowestModesOptions mo = ModesOptions(a.modes, a.min_contacts);
  SpectrumOptions sp;
  sp.density = a.density;
  sp.bins = a.dos_bins;
  sp.min_contacts = o.min_contacts;
  if (!a.dos.empty()) {
    std::string why;
    if (!sp.IsValid(&why)) throw Error("--dos: " + why);
    CheckOutputFile("--dos", a.dos, false);
  }
  const State state = ReadAnyState(a.input);
  std::string law_text;
  const ContactLaw law = a.law.ForState(state, &law_text);
  const bool frictional = a.friction_given || HasTangentialForces(state);
  if (frictional && !a.dos.empty())
    throw Error("--dos: the vibrational density of states is computed for frictionless states only");
  const StateModuliResult res = ComputeStateModuli(request, state, law, law_text, a.input);
  Log("moduli: " + a.input + ", law " + res.law_text + (frictional ? " (frictional stiffness matrix)" : ""));
  if (res.forced) Log("WARNING " + res.warning + "; computing anyway (--force)");
  const ModuliSummary& s = res.summary;
  const std::vector<PairContact>& contacts = res.contacts;
  law_text = res.law_text;
  const double residual = res.residual;
  Log(s.BriefReport());
  LowestModesSummary modes;
  if (a.modes > 0) {
    modes = StateLowestModes(res, mo, state.packing.size());
    Log(modes.BriefReport());
    if (modes.termination != Termination::kConverged) Log("WARNING lowest modes: " + modes.message);
  }
  VibrationalSpectrum spectrum;
  if (!a.dos.empty()) {
    spectrum = ComputeVibrationalSpectrum(sp, contacts, state.packing.radius);
    Log(spectrum.BriefReport());
    WriteDosTable(a.dos, spectrum,
                  {"vibrational density of states of " + a.input + " (jampack moduli --dos; law " + law_text +
                       ", density " + Fmt("%.6g", a.density) + " kg/m^3, rattlers removed)",
                   std::to_string(spectrum.omega.size()) + " modes beyond the translations; omega* = " +
                       Fmt("%.9g", spectrum.omega_star) + " rad/s (the lowest frequency where D reaches half its maximum)"});
    Log("wrote " + a.dos);
  }
  // The one verdict of the state, in the words every command uses (stiffness/jamming_verdict.h).
  const JammingVerdict& verdict = res.verdict;
  Log(verdict.line);
  if (a.json) {
    nlohmann::json j = ModuliSummaryJson(s);
    AddVerdict(j, verdict);
    j["file"] = a.input;
    j["law"] = law_text;
    j["forced"] = residual > a.max_residual;
    j["modes"] = a.modes > 0 ? ModesJson(modes) : nlohmann::json(nullptr);
    if (!a.dos.empty()) {
      j["dos"] = SpectrumJson(spectrum, a.density);
      j["dos"]["file"] = a.dos;
    } else
      j["dos"] = nullptr;
    std::cout << j.dump(2) << std::endl;
  } else {
    PrintText(a.input, law_text, s);
    if (a.modes > 0) PrintModes(modes);
    std::printf("jamming verdict  %s\n", verdict.line.c_str());
  }
}

}  // namespace

void AddModuliCommand(CLI::App& app) {
  auto a = std::make_shared<ModuliArgs>();
  CLI::App* c = app.add_subcommand(
      "moduli", "Elastic moduli of a packing from its stiffness matrix (frictionless, or frictional with tangential "
                "springs and rotations): affine and relaxed C_ijkl, K, G, shear components, G/K, EMT, rigidity");
  c->add_option("input", a->input, "State in force balance (.jpk, .xyz, .data)")->required();
  c->add_flag("--json", a->json, "Print the summary as JSON on stdout (else a text table)");
  c->add_flag("--force", a->force, "Compute even if the state is not in force balance (approximate moduli)");
  c->add_option("--max-residual", a->max_residual,
                "Refuse states with max|F_i|/<F_n> above this unless --force (default 1e-6)");
  a->law.AddTo(c);
  c->add_option("--solver", a->solver, "cholmod (default; frictional: GMRES preconditioned by CHOLMOD), eigen (SimplicialLDLT, frictionless), "
                 "umfpack (sparse LU, frictional) or dense (small N)");
  c->add_option("--min-contacts", a->min_contacts,
                "Rattler rule: fewer contacts, removed recursively (default 4; 2 for a frictional state)");
  c->add_option("--friction", a->friction,
                "Frictional stiffness matrix with Coulomb mu (tangential springs, rotations, sliding contacts); default: "
                "the file's friction when its contacts carry tangential forces");
  c->add_option("--regularization", a->regularization,
                "Relative shift for a singular Hessian (times its mean diagonal; default 1e-10)");
  c->add_option("--rigidity-tol", a->rigidity_tolerance,
                "Rigid when the smallest eigenvalue of C exceeds this times the largest (default 1e-6)");
  c->add_option("--modes", a->modes,
                "Lowest K eigenvalues of the Hessian (frictional: of the symmetric part of the stiffness matrix) beyond "
                "the translations, the zero- and negative-mode counts (jamming certificate, stiffness/modes.h; "
                "default 20, 0 = off)");
  c->add_option("--dos", a->dos,
                "Write the vibrational density of states D(omega) to this CSV (all modes of the mass-weighted Hessian, "
                "dense: N' <= 2000) and report omega*");
  c->add_option("--density", a->density, "Grain density for the masses of --dos [kg/m^3] (default 2500, glass)");
  c->add_option("--dos-bins", a->dos_bins, "Histogram bins of --dos, equal widths in [0, omega_max] (default 100)");
  c->callback([a, c] {
    a->friction_given = c->count("--friction") > 0;
    RunModuli(*a);
  });
}

}  // namespace jampack::app
