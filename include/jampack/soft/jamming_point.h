#pragma once
// The jamming point phi_c of one packing, located by bisection between unjammed and jammed
// minimised states, as in O'Hern, Silbert, Liu & Nagel, PRE 68, 011306 (2003).
//
// A trial at packing fraction phi scales a packing affinely to phi and minimises its energy
// (minimizer.h). The trial is JAMMED when the minimised energy per particle stays above the
// minimiser's unjammed_energy threshold (MinimizerOptions::unjammed_energy, in E* l^3 for Hertz
// or epsilon for the harmonic law: 1e-25 by default, i.e. overlaps ~1e-10 R), otherwise
// UNJAMMED. A minimisation that stalls on a hypostatic network (fewer contacts among
// non-rattlers than 3 (N' - 1) + 1, a packing still unjamming critically slowly) counts as
// unjammed; so does one that stalls on another network (counted apart: other_stalls), since
// the final check of step 3 corrects a wrong "unjammed".
//
// Protocol:
//   1. minimise at the input phi_0; if unjammed, compress in steps (each from the last
//      unjammed packing) until a trial jams; if jammed, decompress from the jammed packing in
//      steps until a trial unjams. The first step is initial_step and each next one doubles, up
//      to 0.032 in phi: a dilute gas (phi 0.3) or an overcompressed packing (0.70) is bracketed
//      in ~10 trials, and a start near phi_c in one or two;
//   2. bisect [phi_lo, phi_hi] (phi_lo unjammed, phi_hi jammed), every trial starting from the
//      JAMMED packing at phi_hi scaled down (a small decompression stays in the same basin,
//      while re-jamming from below near phi_c is critically slow), until
//      phi_hi - phi_lo <= phi_tolerance, then on (to phi_tolerance / 64) while phi_hi is not
//      isostatic (max_isostatic_excess). In that last part a trial that stalls on a network
//      that is not hypostatic (just above phi_c at N = 10^4: jammed, Z' = 6.00, p ~ 1 Pa, but
//      the minimiser cannot balance it) stops the narrowing and is left out of the bracket: it
//      says nothing about phi_c, and every closer trial would stall alike;
//   3. check that the final jammed packing itself unjams at phi_lo (the phi_lo verdict came
//      from an earlier, more compressed packing, which may have rearranged into a different
//      basin on the way down). If it jams there instead, step down from it (steps doubling
//      from the bracket width) until a trial unjams, and go back to 2 (counted in restarts).
// phi_c = (phi_lo + phi_hi) / 2 with the bracket as its uncertainty. On return the state holds
// the jammed packing at phi_hi (just above phi_c: the natural start of a sweep in phi - phi_c),
// with its contact network and forces (State::contacts).
//
// Rejected (Error): invalid options (tolerance not in (0, 1e-2], initial step not in
// (0, 0.05], budget < 1, invalid law or minimiser), invalid or empty state, non-orthorhombic
// box, a Hertz input overlap delta/R > 0.1. A trial whose minimisation fails for another reason
// ends the search (termination and message of that trial; the state is the last jammed packing
// when there is one).
#include "jampack/core/packing.h"
#include "jampack/core/reporter.h"
#include "jampack/core/termination.h"
#include "jampack/soft/energy.h"
#include "jampack/soft/minimizer.h"
#include "jampack/soft/protocols.h"

#include <cstdint>
#include <string>

namespace jampack {

struct JammingPointOptions {
  double phi_tolerance = 1e-6;   // final bracket width phi_hi - phi_lo [-]
  double initial_step = 1e-3;    // bracketing step in phi [-]
  int max_minimizations = 200;   // budget over all trials
  // With a value >= 0: once the bracket is phi_tolerance wide, go on bisecting (down to
  // phi_tolerance / 64) while the jammed end has more than this many contacts beyond the
  // isostatic count. Near phi_c the excess grows as ~N (phi - phi_c)^(1/2): at N = 1000 and
  // 5e-7 above phi_c it can be 3. Default 2: the returned packing is isostatic (excess 0, 1 or
  // 2) whenever phi_tolerance / 64 allows; a crystal, hyperstatic at its jamming point, costs six
  // more trials. -1: off.
  int max_isostatic_excess = 2;
  ContactLaw law;                // default: Hertz, the seed's glass
  MinimizerOptions minimizer = ProtocolMinimizerDefaults();
  bool IsValid(std::string* why) const;
};

struct JammingPointSummary {
  Termination termination = Termination::kFailure;
  std::string message;
  double phi_c = 0.0;              // (phi_lo + phi_hi) / 2 [-]
  double phi_lo = 0.0;             // largest unjammed trial [-]
  double phi_hi = 0.0;             // smallest jammed trial [-] (the returned packing)
  double pressure = 0.0;           // virial pressure at phi_hi [Pa]
  double energy_per_particle = 0.0;  // at phi_hi [J]
  double z_nonrattler = 0.0;       // at phi_hi
  double rattler_fraction = 0.0;   // at phi_hi
  long isostatic_excess = 0;       // at phi_hi: N_c - [3 (N' - 1) + 1] (+ 5 with the cell shape relaxed)
  double residual = 0.0;           // of the phi_hi minimisation
  std::int64_t minimizations = 0;
  std::int64_t iterations = 0;
  std::int64_t hypostatic_stalls = 0;  // trials counted unjammed because they stalled hypostatic
  // Trials that stalled on a network that is not hypostatic (critically slow relaxation just
  // above phi_c at large N): counted unjammed too. If one was in fact jammed, phi_lo sits above
  // phi_c and step 3 (the check from the final packing) finds it and re-brackets.
  std::int64_t other_stalls = 0;
  // A trial of the narrowing towards an isostatic phi_hi (bracket already within phi_tolerance)
  // stalled on a network that is not hypostatic: the narrowing stopped there, that trial left
  // out of the bracket (see step 2 in the header).
  bool isostatic_narrowing_stopped = false;
  std::int64_t restarts = 0;       // step 3 found phi_lo stale and re-bracketed
  double wall_seconds = 0.0;
  double minimize_seconds = 0.0;   // of which inside Minimize

  std::string BriefReport() const;
};

JammingPointSummary LocateJammingPoint(const JammingPointOptions& options, State& state,
                                       Reporter* reporter = nullptr);

// The JSON form of the summary, as every command prints and records it (sweep.json, compress
// --phi-c): termination, message, phi_c, phi_lo, phi_hi, pressure [Pa], z_nonrattler,
// rattler_fraction, isostatic_excess and the bisection's counts (no timings).
nlohmann::json JammingPointJson(const JammingPointSummary& s);

}  // namespace jampack
