#pragma once
// One packing's compression study as one library call: the per-seed pipeline of `jampack sweep`
// (and of the Python module's sweep()).
//   1. the start: the given state, or a random gas grown by Lubachevsky-Stillinger to jamming;
//   2. the jamming point phi_c, by bisection (soft/jamming_point.h), unless switched off;
//   3. a ladder of compression steps above it (soft/sweep.h RunSweep) with the power-law fits
//      p = A (phi - phi_c)^beta and Z' - Z_iso = A_z (phi - phi_c)^theta;
//   4. optionally the moduli of every step (stiffness/moduli.h) and the onset of shear rigidity.
// It writes no file and prints nothing: an observer sees each state as it is reached (the
// command writes start.jpk, jammed.jpk and step-KK.jpk from it), and the summary has its JSON
// form (PackingSweepJson: the physics of sweep.json). Units: SI.
#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"
#include "jampack/core/size_distribution.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/soft/jamming_point.h"
#include "jampack/soft/sweep.h"
#include "jampack/stiffness/jamming_verdict.h"
#include "jampack/stiffness/moduli.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace jampack {

struct PackingSweepOptions {
  // The generated start (when RunPackingSweep gets no input state): n grains with radii from
  // `sizes` [m] in a random gas at initial_phi, grown as hard spheres (hard_sphere; its seed is
  // the run's seed) until they jam.
  std::size_t n = 1000;
  SizeDistribution sizes;          // default: monodisperse, R = 1e-4 m
  double initial_phi = 0.2;        // (0, 0.3]
  HardSphereOptions hard_sphere;   // growth rate 1e-2
  // The jamming point, located first unless false; phi_tolerance is the bisection's bracket
  // width (0, 1e-2]. The law and minimiser are the ladder's (sweep.law, sweep.minimizer).
  bool locate_jamming_point = true;
  double phi_tolerance = 1e-6;
  // The ladder: law, minimiser, delta_phi above phi_c or target_pressures [Pa], max_step,
  // retries, fits (fit.seed is set to the run's seed; phi_c to the located one).
  SweepOptions sweep;
  // The moduli of every converged step (the ladder's law) and the onset of shear rigidity.
  bool moduli = false;
  // The verdicts' strains of the cell (JammingVerdictOptions::cell_strains): 0 for a fixed
  // cell, kCellShapeStrains when the minimiser relaxes the cell's shape.
  int cell_strains = 0;

  bool IsValid(std::string* why) const;
};

// What a caller sees while the pipeline runs (each may be empty). The states are the ones the
// command writes: the hard-sphere start, the packing just above phi_c, and each ladder step.
struct PackingSweepObserver {
  // After the hard-sphere stage, also when it did not jam (the run then throws).
  std::function<void(const State&, const HardSphereSummary&)> on_hard_sphere;
  // After the bisection; `verdict` is null when the jamming point was not located (the run then
  // throws), else the verdict of the packing just above phi_c.
  std::function<void(const State&, const JammingPointSummary&, const JammingVerdict* verdict)> on_jamming_point;
  // After each ladder step: its index, state, summary and (with moduli, for a converged step) its
  // moduli. The verdict of the last step is in the summary (final_verdict).
  std::function<void(std::size_t step, const State&, const CompressionSummary&, const ModuliSummary* moduli)>
      on_step;
};

struct PackingSweepSummary {
  std::uint64_t seed = 0;
  std::size_t n = 0;
  double phi_start = 0.0;            // of the start (after the hard-sphere stage) [-]
  bool hard_sphere_run = false;      // the start was generated
  HardSphereSummary hard_sphere;
  bool jamming_point_located = false;
  JammingPointSummary jamming_point;
  JammingVerdict jammed_verdict;     // of the packing just above phi_c
  SweepSummary sweep;                // rows, fits, branch, termination
  std::size_t steps = 0;             // ladder steps reached
  JammingVerdict final_verdict;      // of the last step (steps > 0)
  std::vector<ModuliSummary> moduli; // one per converged step (moduli on)
  RigidityOnset rigidity;

  // phi_c: the located one, else the free fit's (NaN if neither).
  double PhiC() const;
  // The exponents users quote: beta with phi_c fixed at the located value when that fit
  // succeeded, else the free fit's; theta of Z'; NaN when not fitted.
  double Beta() const;
  double BetaError() const;
  double Theta() const;
  double ThetaError() const;
};

// Runs the pipeline for one seed from `input` (or, if null, a generated start). Throws Error for
// invalid options, when the hard-sphere stage does not jam and when the jamming point is not
// located; a ladder that stops early is reported in summary.sweep.termination (not thrown).
PackingSweepSummary RunPackingSweep(const PackingSweepOptions& options, std::uint64_t seed, const State* input,
                                    const PackingSweepObserver& observer = {}, Reporter* reporter = nullptr);

// The JSON form (the physics of sweep.json): n, phi_start, hard_sphere, jamming_point (with the
// jammed verdict), phi_c, verdict/jammed/final_state of the last step, termination, message,
// ladder, branch_rows, stress_drops, fire_retries, fit_p_free, fit_p_fixed, fit_z, beta,
// beta_error, theta, theta_error, rows, iterations, final, rigidity (with moduli). No timings.
nlohmann::json PackingSweepJson(const PackingSweepSummary& s);

}  // namespace jampack
