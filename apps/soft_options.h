#pragma once
// Command-line options of the quasi-static soft stage, shared by `generate` and `compress`.
#include "jampack/analysis/contacts.h"
#include "jampack/soft/frictional.h"
#include "jampack/soft/jamming_point.h"
#include "jampack/soft/minimization_cache.h"
#include "jampack/soft/protocols.h"
#include "jampack/stiffness/jamming_verdict.h"
#include "jampack/stiffness/modes.h"
#include "jampack/stiffness/moduli.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <limits>
#include <memory>
#include <optional>
#include <string>

namespace jampack::app {

struct SoftArgs {
  std::string law = "hertz";     // hertz | harmonic
  double shear_modulus = 29e9;   // [Pa]
  double poisson = 0.2;
  double epsilon = 1e-9;         // harmonic energy scale [J]
  std::string minimizer = "lbfgs";
  double force_tolerance = 1e-12;
  double max_step = 1e-3;        // largest affine step in phi
  double max_strain_step = 1e-3; // largest step of the z strain 1 - Lz/Lz0 (uniaxial)
  double pressure_tolerance = 1e-6;  // relative, on a target pressure or sigma_zz
  int force_threads = 1;         // threads of the minimiser's force loop (results do not depend on it)
  // none | shape | all: which cell strains relax with the positions in every minimisation
  // (MinimizerOptions::relax_cell): none, the five shape strains at fixed volume (all six
  // at a pressure target), or all six (pressure targets only).
  std::string relax_cell = "none";
  MinimizationCache* cache = nullptr;  // finished minimisations to reuse (--checkpoint DIR); not serialised

  void AddTo(CLI::App* c);
  ContactLaw Law() const;                 // validated
  MinimizerOptions Minimizer() const;     // validated
  // Error unless --relax-cell fits the target: "all" needs a pressure target, and no relaxation
  // combines with the uniaxial sigma_zz protocol.
  void CheckRelaxCell(bool pressure_target, bool sigma_zz_target) const;
  // The cell strains the verdict's isostatic count adds (JammingVerdictOptions::cell_strains).
  int CellStrains() const { return relax_cell == "none" ? 0 : kCellShapeStrains; }
  nlohmann::json ToJson() const;  // (force_threads included: provenance, not a result-deciding option)
  static SoftArgs FromJson(const nlohmann::json& j);  // inverse of ToJson (nlohmann exceptions if malformed)
};

// Runs the soft stage on `state` with the options in `soft` to the one target that is > 0: an
// isotropic pressure [Pa], a uniaxial sigma_zz [Pa] (z strained only), else the packing
// fraction phi; adds the target to `opts` (provenance: target_pressure_pa, target_sigma_zz_pa
// or target_phi).
CompressionSummary RunSoftTarget(const SoftArgs& soft, double phi, double pressure, double sigma_zz,
                                 State& state, Reporter* reporter, nlohmann::json& opts);


// The frictional stage's options for --friction MU with the soft options: the material of
// --shear-modulus and --poisson with friction mu, --force-tol when given on the command line
// (else the stage's default 1e-9), --minimizer lbfgs (default) or fire as the solver of the
// frozen problems; validated (Error naming the option): mu finite >= 0, Hertz law only, no
// --relax-cell, no --minimizer nlopt, --max-step in (0, 0.1], --pressure-tol in (0, 1).
FrictionalOptions FrictionalFromArgs(const SoftArgs& soft, double mu, bool force_tol_given);

// The frictional stage to the one target that is > 0: an isotropic pressure [Pa], a uniaxial
// sigma_zz [Pa], else the packing fraction phi (increments of at most --max-step in phi, stress
// targets within --pressure-tol); adds the target to `opts` as RunSoftTarget does.
FrictionalSummary RunFrictionalTarget(const SoftArgs& soft, const FrictionalOptions& fo, double phi, double pressure,
                                      double sigma_zz, State& state, Reporter* reporter, nlohmann::json& opts);

// The contact law from its command-line names: law "hertz" | "harmonic", grain shear modulus
// [Pa], Poisson ratio, harmonic energy scale [J]; validated (Error with the option's name).
ContactLaw LawFromOptions(const std::string& law, double shear_modulus, double poisson, double epsilon);

// Where the law of a state comes from (LawForState): the file's law line (State::law), the law
// its provenance records (files of format version 1), or neither (the defaults).
enum class LawSource { kLawLine, kProvenance, kDefaults };
// Values given by the user (a flag or a Python keyword) that override the state's law.
struct LawOverrides {
  std::optional<std::string> law;             // "hertz" or "harmonic"
  std::optional<double> shear_modulus;        // [Pa]
  std::optional<double> poisson;
  std::optional<double> epsilon;              // harmonic energy scale [J]
  bool Any() const { return law || shear_modulus || poisson || epsilon; }
};
// The law for a state (validated): each value of `given` wins; the others come from the state's
// typed law (State::law), else from the law its provenance records (format version 1), else the
// defaults (hertz, G = 29e9 Pa, nu = 0.2, epsilon = 1e-9 J). Density, friction and alpha come
// from the state's law. *source (optional) says where the values not given came from.
ContactLaw LawForState(const State& state, const LawOverrides& given, LawSource* source = nullptr);

// Contact-law options of the commands that evaluate the forces of a given state (moduli,
// convert --to vtk). A value not given on the command line comes from the law recorded in the
// file's provenance (meta.options of `compress` and `sweep` states, meta.options.soft of
// `generate`), else from the defaults below.
struct StateLawArgs {
  std::string law = "hertz";
  double shear_modulus = 29e9;  // [Pa]
  double poisson = 0.2;
  double epsilon = 1e-9;        // harmonic energy scale [J]

  // Registers --law, --shear-modulus, --poisson, --epsilon; `prefix` starts each help text.
  void AddTo(CLI::App* c, const std::string& prefix = "");
  // The command-line values alone, validated (to fail before reading any input).
  ContactLaw CommandLineLaw() const { return LawFromOptions(law, shear_modulus, poisson, epsilon); }
  // The law for a state (validated): each option given on the command line wins; the others
  // come from the state's typed law (State::law, the file's law line), else from the law its
  // provenance records (files of format version 1), else the defaults. Density, friction and
  // alpha come from the state's law. *description says which law and where it came from, e.g.
  // "hertz (G = 2.9e+10 Pa, nu = 0.2), from the file's law line".
  ContactLaw ForState(const State& state, std::string* description) const;

 private:
  CLI::Option *law_opt_ = nullptr, *shear_opt_ = nullptr, *poisson_opt_ = nullptr, *epsilon_opt_ = nullptr;
};



// The header of a state compress writes (and the frictional ramp's states): provenance, the
// input's seed, options, the input's header under input_meta, the summary without timings
// under "compress".
void SetOutputMeta(State& state, const nlohmann::json& input_meta, const nlohmann::json& provenance,
                   const nlohmann::json& opts, const nlohmann::json& summary);

// compress --friction MU --sigma-zz S1,S2,...: the paper's uniaxial protocol quasi-statically,
// one equilibrium per target in the order given, each written as OUTPUT/target-KK.jpk
// (atomically, as it is reached) with a row of OUTPUT/ramp.csv (rewritten after each target),
// and OUTPUT/ramp.json at the end (also returned). A target not reached stops the run: its
// last state goes to OUTPUT/target-KK.failed.jpk, the targets before it stay, *failed_json
// gets the targets so far, and it throws Error. OUTPUT/checkpoint.jpk holds the ramp's progress
// (the targets done and, every checkpoint_every seconds [s], the current target's frictional
// snapshot); `resume` continues from it (Error without one, or with other options), to the
// same states, bit for bit, as the uninterrupted run; it is removed when the ramp completes.
nlohmann::json RunFrictionalRamp(const SoftArgs& soft, FrictionalOptions fo, double mu,
                                 const std::vector<double>& sigma_zz, const std::string& output, State& state,
                                 nlohmann::json opts, nlohmann::json provenance, Reporter* reporter,
                                 double checkpoint_every, bool resume, nlohmann::json* failed_json = nullptr);


// compress --shear PLANE:GAMMA [--shear-steps K]: the validated options (the CLI's messages;
// no --relax-cell: the shear prescribes the cell), and the "shear" block of the JSON summary
// (the stress tensor after every step, compressive positive).
SimpleShearOptions ShearFromArgs(const std::string& spec, int steps, const SoftArgs& soft);

// The jamming point from any input (a dilute gas, a hard-sphere packing, an overcompressed
// packing): LocateJammingPoint with the soft options and bracket width phi_tol, then the
// figures of the returned packing (just above phi_c) as a CompressionSummary; *jamming_point
// gets JammingPointJson (the bisection goes on below phi_tol, to phi_tol / 64, while the
// jammed end has an isostatic excess above 2). Shared by `compress --phi-c` and `generate --jam`.
CompressionSummary RunJammingPoint(const SoftArgs& soft, double phi_tol, State& state, Reporter* reporter,
                                   nlohmann::json& opts, nlohmann::json* jamming_point);

// The cell strains recorded in a state's provenance (meta.options.relax_cell or
// meta.options.soft.relax_cell; 0 when absent or "none").
int CellStrainsOf(const nlohmann::json& meta);
// A log line for a soft state that is unstable to shear in a cell that was not relaxed: how to
// make a shear-stable one ("" otherwise).
std::string ShearHint(const JammingVerdict& v, const SoftArgs& soft);

// The moduli of a state as `jampack moduli` and `jampack.moduli` compute them: frictionless
// (stiffness/moduli.h) or, for a state whose contacts carry tangential forces or with a given
// friction, frictional (stiffness/frictional_stiffness.h, mu from the state's options.friction
// unless given). Error (prefixed with `name`) when out of balance beyond
// options.max_residual unless `force`, or for a frictional state with no known mu.
struct StateModuliRequest {
  ModuliOptions options;       // solver, regularisation, rigidity tolerance, max_residual; law ignored
  int min_contacts = -1;       // rattler rule; -1: 4 frictionless, 2 frictional
  bool force = false;          // compute even out of balance (then `warning` says so)
  bool friction_given = false;
  double friction = 0.0;       // mu, with friction_given
  bool keep_factor = false;    // keep the moduli's factorisation for StateLowestModes (`factor`)
  bool IsValid(std::string* why) const;  // the options, --min-contacts and --friction (one line)
};
struct StateModuliResult {
  ModuliSummary summary;
  JammingVerdict verdict;
  double residual = 0.0;                 // force (and torque) balance of the input
  bool forced = false;                   // residual above max_residual, computed under `force`
  std::string warning;                   // the out-of-balance line when forced, else ""
  std::string law_text;                  // the law, with mu when frictional
  std::vector<PairContact> contacts;     // the frictionless contacts (empty when frictional)
  // Frictional states: their contacts with history, mu and the rattler rule used (0 otherwise).
  std::vector<FrictionalContact> frictional_contacts;
  double friction = 0.0;
  int min_contacts = 0;
  // With request.keep_factor: the moduli's positive definite factorisation (null when there was
  // none), which StateLowestModes reuses instead of factorising the same matrix again.
  std::shared_ptr<const PinnedFactor> factor;
};
StateModuliResult ComputeStateModuli(const StateModuliRequest& request, const State& state, const ContactLaw& law,
                                     const std::string& law_text, const std::string& name);
// `moduli --modes K` of the same state (jampack.moduli(modes=K)): the lowest eigenvalues of the
// Hessian (frictionless; `options.min_contacts` its rattler rule) or of the symmetric part of the
// frictional stiffness matrix (res's contacts, mu and rattler rule), and their JSON form.
LowestModesSummary StateLowestModes(const StateModuliResult& res, LowestModesOptions options, std::size_t n);
// The validated options of `--modes K` (K >= 0; 0 = none, then k = 1 unused) with the
// `--min-contacts` flag (< 0: the default 4; a frictional state's rule is its own).
LowestModesOptions ModesOptions(long long k, int min_contacts);


}  // namespace jampack::app
