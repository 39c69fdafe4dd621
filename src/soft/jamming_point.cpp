// Jamming point by bisection (see jamming_point.h).
#include "jampack/soft/jamming_point.h"

#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/neighbor/verlet_list.h"
#include "input_checks.h"

#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <utility>

namespace jampack {
namespace {

constexpr double kMaxBracketStep = 0.032;  // largest bracketing step in phi [-]

struct Trial {
  Packing packing;
  double phi = 0.0;
  bool jammed = false;
  bool ok = false;            // the minimisation ended in a usable verdict
  MinimizerSummary m;
  ContactNetwork net;
  // Stalled on a network that is not hypostatic (counted unjammed, but left out once the
  // bracket is within the tolerance).
  bool OtherStall() const { return m.stalled && net.isostatic_excess >= 0; }
};

}  // namespace

bool JammingPointOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (!std::isfinite(phi_tolerance) || !(phi_tolerance > 0.0) || phi_tolerance > 1e-2)
    s << "jamming point: phi tolerance must be in (0, 1e-2] (got " << phi_tolerance << ")";
  else if (!std::isfinite(initial_step) || !(initial_step > 0.0) || initial_step > 0.05)
    s << "jamming point: initial step must be in (0, 0.05] (got " << initial_step << ")";
  else if (max_minimizations < 1)
    s << "jamming point: max minimizations must be >= 1 (got " << max_minimizations << ")";
  else if (max_isostatic_excess < -1)
    s << "jamming point: max isostatic excess must be >= 0, or -1 for off (got " << max_isostatic_excess << ")";
  else {
    std::string w;
    if (!law.IsValid(&w)) return Fail(why, "jamming point: " + w);
    if (!minimizer.IsValid(&w)) return Fail(why, "jamming point: " + w);
    return true;
  }
  return Fail(why, s.str());
}

std::string JammingPointSummary::BriefReport() const {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "jamming point: %s; phi_c = %.9f (bracket [%.9f, %.9f]), at phi_hi p = %.4g Pa, "
                "z' = %.4f, excess %ld, rattlers %.2f %%, %lld minimisations (%lld hypostatic "
                "stalls, %lld other stalls, %lld re-brackets)%s, %.2f s",
                TerminationName(termination), phi_c, phi_lo, phi_hi, pressure, z_nonrattler,
                isostatic_excess, 100.0 * rattler_fraction, static_cast<long long>(minimizations),
                static_cast<long long>(hypostatic_stalls), static_cast<long long>(other_stalls),
                static_cast<long long>(restarts),
                isostatic_narrowing_stopped ? ", narrowing for isostaticity stopped by a stall" : "", wall_seconds);
  return buf;
}

JammingPointSummary LocateJammingPoint(const JammingPointOptions& options, State& state,
                                       Reporter* reporter) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  CheckProtocolInput(state, options.law, true, "jamming point");

  JammingPointSummary out;
  std::ostringstream msg, stop_note;
  ContactNetworkOptions co;
  co.gap_tolerance = 0.0;  // any overlap is a contact, as in the energy
  co.cell_strains = RelaxedCellStrains(options.minimizer);  // a relaxed cell's strains count too

  // One trial: scale a copy of `from` to phi and minimise.
  auto Run = [&](const Packing& from, double phi) {
    Trial t;
    t.packing = from;
    ScaleToPhi(t.packing, phi);
    t.phi = t.packing.PackingFraction();
    t.m = Minimize(options.minimizer, options.law, t.packing, reporter);
    ++out.minimizations;
    out.iterations += t.m.iterations;
    out.minimize_seconds += t.m.wall_seconds;
    t.net = FindContacts(t.packing, co);
    if (t.m.termination == Termination::kConverged) {
      t.ok = true;
      t.jammed = !t.m.unjammed;
    } else if (t.m.termination == Termination::kFailure && t.m.stalled) {
      t.ok = true;  // a stall: still relaxing critically slowly; counted unjammed (step 3 checks)
      t.jammed = false;
      ++(t.OtherStall() ? out.other_stalls : out.hypostatic_stalls);
    }
    if (reporter) {
      char line[200];
      const char* verdict = t.jammed ? "jammed" : "unjammed";
      if (!t.ok) verdict = "failed";
      else if (t.m.stalled) verdict = t.OtherStall() ? "stalled, network not hypostatic" : "stalled, hypostatic (unjammed)";
      std::snprintf(line, sizeof line, "phi %.10f: %s (p %.4g Pa, z' %.3f, residual %.2g)", t.phi, verdict,
                    t.m.pressure, t.net.z_nonrattler, t.m.residual);
      if (!reporter->OnProgress(Progress{"jamming point", -1.0, line, true})) {
        t.ok = false;
        t.m.termination = Termination::kUserStopped;
        t.m.message = "stopped by the reporter";
      }
    }
    return t;
  };

  Trial hi, lo;
  bool have_hi = false, have_lo = false;
  auto Finish = [&](Termination term) {
    out.termination = term;
    if (have_hi) {
      state.packing = hi.packing;
      VerletList list(0.0);
      list.Build(state.packing);
      const EnergyResult r = ComputeEnergy(state.packing, options.law, list, true);
      state.contacts = ToContacts(r);
      state.law = options.law;
      out.phi_hi = hi.phi;
      out.pressure = r.pressure;
      out.energy_per_particle = r.energy / static_cast<double>(state.packing.size());
      out.z_nonrattler = hi.net.z_nonrattler;
      out.rattler_fraction = hi.net.rattler_fraction;
      out.isostatic_excess = hi.net.isostatic_excess;
      out.residual = hi.m.residual;
    }
    if (have_lo) out.phi_lo = lo.phi;
    if (have_lo && have_hi) out.phi_c = 0.5 * (out.phi_lo + out.phi_hi);
    out.message = msg.str();
    out.wall_seconds =
        Since(t0);
    return out;
  };
  auto Budget = [&]() { return out.minimizations >= options.max_minimizations; };
  auto Failed = [&](const Trial& t) {
    msg << "minimisation at phi = " << t.phi << " failed: " << t.m.message;
    return Finish(t.m.termination == Termination::kConverged ? Termination::kFailure : t.m.termination);
  };

  // 1. Bracket.
  Trial cur = Run(state.packing, state.packing.PackingFraction());
  if (!cur.ok) return Failed(cur);
  const bool start_jammed = cur.jammed;
  (start_jammed ? hi : lo) = std::move(cur);
  (start_jammed ? have_hi : have_lo) = true;
  // Steps double after each trial (at most kMaxBracketStep), so that a dilute gas or an
  // overcompressed packing is bracketed in a few trials; the bisection narrows the bracket.
  double step = options.initial_step;
  while (!(have_hi && have_lo)) {
    if (Budget()) {
      msg << "minimisation budget exhausted while bracketing phi_c";
      return Finish(Termination::kMinimizationBudget);
    }
    const Trial& from = start_jammed ? hi : lo;
    const double phi = from.phi + (start_jammed ? -1.0 : 1.0) * step;
    step = std::min(2.0 * step, std::max(options.initial_step, kMaxBracketStep));
    if (phi > kMaxProtocolPhi || phi < 0.05) {
      msg << "no jamming transition found for phi in [0.05, " << kMaxProtocolPhi << "]";
      return Finish(Termination::kFailure);
    }
    Trial t = Run(from.packing, phi);
    if (!t.ok) return Failed(t);
    if (t.jammed) {
      hi = std::move(t);
      have_hi = true;
    } else {
      lo = std::move(t);
      have_lo = true;
    }
  }

  // 2. Bisect, always from the jammed end; then check that the final jammed packing itself
  //    unjams at phi_lo. The verdict at phi_lo came from an earlier (more compressed) jammed
  //    packing, whose basin may differ: a packing that rearranged on the way down can jam again
  //    below phi_lo. Then phi_lo is stale: step down from the packing that jammed there (steps
  //    doubling from the bracket width) until one unjams, and bisect again.
  // Below phi_tolerance the bracket narrows only towards an isostatic phi_hi. A trial there that
  // stalls on a network that is not hypostatic ends that: it is (measured at N = 10^4, p ~ 0.2-1
  // Pa, Z' = 6.00) a packing still jammed that the minimiser cannot balance so close to phi_c,
  // so it proves nothing about phi_c, and every further trial would stall the same way. It
  // leaves the bracket as it was (not counted as phi_lo: that would move phi_c up by a wrong
  // "unjammed"); the summary says so (isostatic_narrowing_stopped).
  bool isostatic_stop = false;
  auto Narrow = [&]() {
    const double w = hi.phi - lo.phi;
    if (w > options.phi_tolerance) return true;
    return !isostatic_stop && options.max_isostatic_excess >= 0 &&
           hi.net.isostatic_excess > options.max_isostatic_excess && w > options.phi_tolerance / 64.0;
  };
  // Secant steps: in one basin just above phi_c, p ~ (phi - phi_c)^(alpha - 1) (Hertz 3/2), so
  // x = p^(1/(alpha - 1)) is linear in phi and the last two jammed trials extrapolate phi_c.
  // While the estimate still moves, the next trial goes a quarter tolerance q above it
  // (expected jammed: a new hi, and a better estimate); once two estimates agree within q, q
  // below it (expected unjammed: the bracket closes). Any trial inside (phi_lo, phi_hi)
  // keeps the invariant (lo unjammed, hi jammed), and a secant step that does not halve the
  // bracket is followed by a bisection, so the search converges as plain bisection would at worst.
  const double law_exponent = options.law.kind == ContactLaw::kHertz ? 1.5 : options.law.alpha - 1.0;
  auto X = [&](double p) { return p > 0.0 ? std::pow(p, 1.0 / law_exponent) : 0.0; };
  double prev_phi = 0.0, prev_x = 0.0;  // the jammed trial before hi (more compressed)
  bool have_prev = false, force_bisection = false, have_est = false;
  double last_est = 0.0;
  long hi_version = 0, lo_hi_version = -1;  // lo ran from the current hi's packing when equal
  for (;;) {
    while (Narrow()) {
      if (Budget()) {
        msg << "minimisation budget exhausted with phi_c in [" << lo.phi << ", " << hi.phi << "]";
        return Finish(Termination::kMinimizationBudget);
      }
      const double w = hi.phi - lo.phi;
      const double q = 0.25 * std::min(w, options.phi_tolerance);
      double next = 0.5 * (lo.phi + hi.phi);
      bool secant = false;
      if (have_prev && !force_bisection) {
        const double x1 = X(hi.m.pressure);
        if (x1 > 0.0 && prev_x > x1) {  // (prev_phi > hi.phi always: hi only moves down)
          const double est = hi.phi - x1 * (prev_phi - hi.phi) / (prev_x - x1);
          // (Measured: aiming a quarter of the way to hi instead, so that no trial decompresses
          // from far above to the edge of phi_c, brought N = 1000 back to bisection's 13 trials;
          // a stall there at N = 10^4 is counted unjammed and corrected by step 3.)
          const double target = (have_est && std::abs(est - last_est) < q) ? est - q : est + q;
          last_est = est;
          have_est = true;
          if (target > lo.phi + 0.01 * w && target < hi.phi - 0.01 * w) {
            next = target;
            secant = true;
          }
        }
      }
      Trial t = Run(hi.packing, next);
      if (!t.ok) return Failed(t);
      if (t.OtherStall() && w <= options.phi_tolerance) {
        isostatic_stop = true;
        out.isostatic_narrowing_stopped = true;
        stop_note << "; the narrowing towards an isostatic phi_hi (excess " << hi.net.isostatic_excess
                  << ") stopped at the stalled trial at phi = " << t.phi << " (p " << t.m.pressure
                  << " Pa, residual " << t.m.residual << ", network not hypostatic), left out of the bracket";
        continue;
      }
      const double new_w = t.jammed ? t.phi - lo.phi : hi.phi - t.phi;
      force_bisection = secant && new_w > 0.5 * w;
      if (t.jammed) {
        prev_phi = hi.phi;
        prev_x = X(hi.m.pressure);
        have_prev = true;
        hi = std::move(t);
        ++hi_version;
      } else {
        lo = std::move(t);
        lo_hi_version = hi_version;
      }
    }
    // The check below is the lo trial itself when lo ran from the current hi's packing.
    if (lo_hi_version == hi_version) break;
    if (Budget()) {
      msg << "minimisation budget exhausted while checking phi_c in [" << lo.phi << ", " << hi.phi << "]";
      return Finish(Termination::kMinimizationBudget);
    }
    Trial check = Run(hi.packing, lo.phi);
    if (!check.ok) return Failed(check);
    if (!check.jammed) break;
    ++out.restarts;
    double step = 2.0 * (hi.phi - lo.phi);
    hi = std::move(check);
    ++hi_version;
    have_prev = have_est = false;  // another basin: the old secant points do not apply
    for (;;) {
      if (Budget()) {
        msg << "minimisation budget exhausted while re-bracketing phi_c below " << hi.phi;
        return Finish(Termination::kMinimizationBudget);
      }
      if (hi.phi - step < 0.05) {
        msg << "no unjammed packing found down to phi = 0.05";
        return Finish(Termination::kFailure);
      }
      Trial t = Run(hi.packing, hi.phi - step);
      if (!t.ok) return Failed(t);
      if (!t.jammed) {
        lo = std::move(t);
        lo_hi_version = hi_version;
        break;
      }
      hi = std::move(t);
      ++hi_version;
      step *= 2.0;
    }
  }
  msg << "phi_c = " << 0.5 * (lo.phi + hi.phi) << " +- " << 0.5 * (hi.phi - lo.phi) << stop_note.str();
  return Finish(Termination::kConverged);
}

nlohmann::json JammingPointJson(const JammingPointSummary& s) {
  return {{"termination", TerminationName(s.termination)},
          {"message", s.message},
          {"phi_c", s.phi_c},
          {"phi_lo", s.phi_lo},
          {"phi_hi", s.phi_hi},
          {"pressure", s.pressure},
          {"z_nonrattler", s.z_nonrattler},
          {"rattler_fraction", s.rattler_fraction},
          {"isostatic_excess", s.isostatic_excess},
          {"minimizations", s.minimizations},
          {"hypostatic_stalls", s.hypostatic_stalls},
          {"other_stalls", s.other_stalls},
          {"restarts", s.restarts},
          {"isostatic_narrowing_stopped", s.isostatic_narrowing_stopped}};
}

}  // namespace jampack
