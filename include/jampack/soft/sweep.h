#pragma once
// Quasi-static compression sweep: a ladder of increasing targets, each reached from the previous
// step's minimised state (protocols.h), one row of figures per step, and a power-law fit of
// p(phi) with phi_c free (analysis/power_law.h).
//
// Ladder: exactly one of
//   target_pressures  [Pa], strictly increasing, > 0: CompressToPressure per step;
//   delta_phi         [-], strictly increasing, > 0, above phi_ref: CompressToPhi to
//                     phi_ref + delta_phi[k] per step, with phi_ref = phi_c when given (the
//                     start is then normally LocateJammingPoint's packing just above phi_c),
//                     else the starting packing fraction phi_0. Targets must lie above phi_0.
// LogSpaced(a, b, n) gives n values from a to b (0 < a < b, n >= 2) equally spaced in log.
//
// After every step the callback (if any) is called with the state and the step's summary, so
// that the caller can write one state per step. A step that does not converge ends the sweep
// (termination and message of that step; the rows so far are kept).
//
// Fits, over the rows with p > 0 on the continuous compression branch (at least 3; a fit that
// throws leaves its *_ok false and says why in its message). The branch ends before the first
// row whose p or phi does not increase over the previous row's: a rearrangement that released
// stress (or an unjamming), after which the packing has a different jamming point, so a power
// law in phi - phi_c no longer describes it. Such rows are kept in the table and counted in
// stress_drops. (Measured: 2 of 4 Hertz packings of N = 1000 from a rate-0.03 start, with
// L-BFGS, at phi - phi_c ~ 1e-4 to 1e-3.)
//   fit        p = A (phi - phi_c)^beta with phi_c free (FitPowerLaw);
//   fit_fixed  the same with phi_c fixed at options.phi_c (only when phi_c is given);
//   z_fit      Z' - Z_iso = A_z (phi - phi_c)^theta with phi_c fixed at options.phi_c, or at the
//              free fit's phi_c when none is given. Z' = 2 N_c / N' over non-rattlers and
//              Z_iso = 2 [3 (N' - 1) + 1] / N' (= 6 - 4/N', the isostatic count of a periodic
//              packing, so Z' - Z_iso = 2 * isostatic_excess / N'); rows with excess <= 0 are
//              left out.
//
// Inputs are rejected (Error) when the ladder is empty, both or neither kind is given, values
// are not finite, not > 0 or not strictly increasing, or the per-step options are invalid
// (the protocols validate state, law and minimiser).
#include "jampack/analysis/power_law.h"
#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"
#include "jampack/soft/protocols.h"

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace jampack {

// n values from a to b equally spaced in log (first a, last b exactly). Error unless
// 0 < a < b finite and n >= 2.
std::vector<double> LogSpaced(double a, double b, int n);

struct SweepOptions {
  std::vector<double> target_pressures;  // [Pa]
  std::vector<double> delta_phi;         // [-], above the starting phi
  ContactLaw law;
  MinimizerOptions minimizer = ProtocolMinimizerDefaults();
  // Per-step protocol settings (CompressToPressureOptions / CompressToPhiOptions).
  double relative_tolerance = 1e-6;  // pressure ladder
  double max_step = 1e-3;            // both ladders
  int max_minimizations = 100;       // pressure ladder, per step
  PowerLawOptions fit;               // bootstrap settings of the fits
  // A step (after the first) whose minimised state has a lower p or phi than the previous
  // step's is redone from the previous state with FIRE 2.0 (same tolerances), and FIRE's state
  // is kept when it stays on the branch (SweepRow::fire_retry). Only when minimizer is not FIRE.
  // Measured: harmonic N = 1000 seed 6 unjams at its second rung with both L-BFGS (ours and
  // NLopt's: long steps along soft directions leave the basin) and stays jammed with FIRE.
  bool retry_drops_with_fire = true;
  // Jamming point of the start [-] (LocateJammingPoint), or NaN: unknown (the delta-phi ladder
  // is then above the starting phi, and the fits use the free phi_c).
  double phi_c = std::numeric_limits<double>::quiet_NaN();
  bool IsValid(std::string* why) const;
};

struct SweepRow {
  int step = 0;
  double target = 0.0;         // target pressure [Pa] or target phi [-]
  double phi = 0.0;            // [-]
  double pressure = 0.0;       // [Pa]
  double sigma_xx = 0.0, sigma_yy = 0.0, sigma_zz = 0.0;  // [Pa], compressive positive
  double z_mean = 0.0, z_nonrattler = 0.0, rattler_fraction = 0.0;  // [-]
  double energy = 0.0;         // [J]
  double residual = 0.0;       // last minimisation's residual
  long isostatic_excess = 0;   // N_c - [3 (N' - 1) + 1] among non-rattlers
  std::size_t nonrattlers = 0; // N'
  std::int64_t iterations = 0; // minimiser iterations of the step (with a retry's)
  bool fire_retry = false;     // the step was redone with FIRE (SweepOptions::retry_drops_with_fire)
};

struct SweepSummary {
  Termination termination = Termination::kFailure;
  std::string message;
  bool pressure_ladder = true;
  std::vector<SweepRow> rows;
  std::size_t branch_rows = 0;   // rows[0, branch_rows): the continuous branch used by the fits
  std::size_t stress_drops = 0;  // rows whose p or phi did not increase over the previous one
  std::size_t fire_retries = 0;  // steps redone with FIRE that then stayed on the branch
  bool fit_ok = false;
  std::string fit_message;
  PowerLawFit fit;             // p = A (phi - phi_c)^beta: beta = fit.b, phi_c = fit.x_c
  bool fit_fixed_ok = false;   // same, phi_c = options.phi_c
  std::string fit_fixed_message;
  PowerLawFit fit_fixed;
  bool z_fit_ok = false;       // Z' - Z_iso = A_z (phi - phi_c)^theta: theta = z_fit.b
  std::string z_fit_message;
  PowerLawFit z_fit;
  double wall_seconds = 0.0;
};

// The length of the continuous branch: the index of the first row whose pressure or phi does
// not increase over the previous row's (rows.size() if none); *drops (if given) = the number of
// such rows.
std::size_t ContinuousBranch(const std::vector<SweepRow>& rows, std::size_t* drops = nullptr);

using SweepCallback = std::function<void(const State&, const CompressionSummary&)>;

SweepSummary RunSweep(const SweepOptions& options, State& start,
                      const SweepCallback& callback = SweepCallback(),
                      Reporter* reporter = nullptr);

// CSV: the header_comment lines (each prefixed "# "), a units line, the column names, one line
// per row (17 significant digits). Written atomically (io/atomic_file.h); Error on failure.
void WriteSweepCsv(const std::vector<SweepRow>& rows, const std::string& path,
                   const std::string& header_comment = std::string());

// The JSON form of a row (sweep.json "rows"): step, target, phi, pressure [Pa], sigma (xx, yy,
// zz) [Pa], z_mean, z_nonrattler, rattler_fraction, energy [J], residual_force,
// isostatic_excess, nonrattlers, iterations, fire_retry.
nlohmann::json SweepRowJson(const SweepRow& r);

}  // namespace jampack
