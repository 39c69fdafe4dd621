// Quasi-static compression protocols (see protocols.h).
#include "jampack/soft/protocols.h"

#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/neighbor/verlet_list.h"
#include "input_checks.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

namespace jampack {

namespace {

bool CheckCommon(const ContactLaw& law, const MinimizerOptions& minimizer, const char* who,
                 std::string* why) {
  std::string w;
  if (!law.IsValid(&w)) return Fail(why, std::string(who) + ": " + w);
  if (!minimizer.IsValid(&w)) return Fail(why, std::string(who) + ": " + w);
  if (minimizer.target_pressure != 0.0)
    return Fail(why, std::string(who) + ": the minimiser's target pressure is set by the protocol (leave it 0)");
  return true;
}

EnergyResult Evaluate(const Packing& p, const ContactLaw& law) {
  VerletList list(0.0);
  list.Build(p);
  return ComputeEnergy(p, law, list, true);
}

// Fills the summary figures from the final packing and writes the contact network to the state.
// With the cell shape relaxed the isostatic count has its strains too (RelaxedCellStrains).
void Finish(const ContactLaw& law, const MinimizerOptions& mo, State& state, CompressionSummary* s) {
  const EnergyResult r = Evaluate(state.packing, law);
  s->phi = state.packing.PackingFraction();
  s->pressure = r.pressure;
  s->stress = r.stress;
  s->energy = r.energy;
  s->contacts = r.n_contacts;
  s->max_overlap = r.max_overlap;
  ContactNetworkOptions co;
  co.gap_tolerance = 0.0;  // any overlap is a contact, as in the energy
  co.cell_strains = RelaxedCellStrains(mo);
  const ContactNetwork net = FindContacts(state.packing, co);
  s->z_mean = 2.0 * static_cast<double>(r.n_contacts) / static_cast<double>(state.packing.size());
  s->z_nonrattler = net.z_nonrattler;
  s->rattler_fraction = net.rattler_fraction;
  s->nonrattlers = net.n_nonrattlers;
  s->contacts_nonrattler = net.contacts_nonrattler;
  s->isostatic_excess = net.isostatic_excess;
  state.contacts = ToContacts(r);
  state.law = law;
}

// Minimises `packing` in place and records the point.
MinimizerSummary MinimizeHere(const MinimizerOptions& mo, const ContactLaw& law, Packing& packing,
                              Reporter* reporter, CompressionSummary* s) {
  MinimizerSummary m = Minimize(mo, law, packing, reporter);
  CompressionPoint pt;
  pt.phi = packing.PackingFraction();
  pt.pressure = m.pressure;
  pt.stress = m.stress;
  pt.residual = m.residual;
  pt.iterations = m.iterations;
  pt.termination = m.termination;
  s->history.push_back(pt);
  s->iterations += m.iterations;
  s->minimize_seconds += m.wall_seconds;
  ++s->minimizations;
  s->residual = m.residual;
  s->unjammed = m.unjammed;
  if (m.roundoff_limited) s->roundoff_limited = true;
  return m;
}

bool Progressed(Reporter* reporter, const char* stage, double fraction, const std::string& line,
                bool milestone = false) {
  return !reporter || reporter->OnProgress(Progress{stage, fraction, line, milestone});
}

// Step k of n of a stepped protocol reported; false if the reporter stops the run (before the
// last step: the summary then says so).
bool StepReported(Reporter* reporter, const char* stage, int k, int n, const char* line, CompressionSummary* sum,
                  std::ostringstream& msg) {
  if (Progressed(reporter, stage, n > 0 ? double(k) / n : 1.0, line, true)) return true;
  if (k < n) {
    sum->termination = Termination::kUserStopped;
    msg << "stopped by the reporter after step " << k << "/" << n;
  }
  return false;
}

std::string OverlapNote(double max_overlap, const ContactLaw& law) {
  if (law.kind != ContactLaw::kHertz || max_overlap <= kMaxHertzOverlap) return "";
  std::ostringstream s;
  s << "; warning: overlap delta/R reached " << max_overlap << " > " << kMaxHertzOverlap
    << " (beyond Hertz theory)";
  return s.str();
}

}  // namespace

double CheckProtocolInput(const State& state, const ContactLaw& law, bool refuse_overlap, const char* who) {
  std::string why;
  if (!state.IsValid(&why)) throw Error(std::string(who) + ": " + why);
  if (state.packing.size() == 0) throw Error(std::string(who) + ": the packing has no particles");
  if (!state.packing.box.IsUpperTriangular())
    throw Error(std::string(who) + ": the cell matrix must be upper triangular (LAMMPS's triclinic convention)");
  const double phi = state.packing.PackingFraction();
  if (!(phi > 0.0) || !std::isfinite(phi))
    throw Error(std::string(who) + ": input packing fraction is not positive");
  if (law.kind == ContactLaw::kHertz && refuse_overlap) {
    const EnergyResult r = Evaluate(state.packing, law);
    if (r.max_overlap > kMaxHertzOverlap) {
      std::ostringstream s;
      s << who << ": input overlap delta/R = " << r.max_overlap << " exceeds " << kMaxHertzOverlap
        << " (Hertz contact law invalid there); start from a less compressed packing";
      throw Error(s.str());
    }
  }
  return phi;
}

void ScaleToPhi(Packing& packing, double phi) {
  if (!(phi > 0.0) || !std::isfinite(phi)) throw Error("scale to phi: target must be finite and > 0");
  const double s = std::cbrt(packing.PackingFraction() / phi);
  packing.box = Box::FromMatrix(packing.box.h() * s);
  for (Vec3& x : packing.position) x *= s;
}

bool CompressToPhiOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (!std::isfinite(target_phi) || !(target_phi > 0.0) || target_phi > kMaxProtocolPhi)
    s << "compress to phi: target phi must be in (0, " << kMaxProtocolPhi << "] (got " << target_phi << ")";
  else if (steps < 0)
    s << "compress to phi: steps must be >= 0 (got " << steps << ")";
  else if (!std::isfinite(max_step) || !(max_step > 0.0))
    s << "compress to phi: max step must be finite and > 0 (got " << max_step << ")";
  else
    return CheckCommon(law, minimizer, "compress to phi", why);
  return Fail(why, s.str());
}

bool CompressToPressureOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (!std::isfinite(target_pressure) || !(target_pressure > 0.0))
    s << "compress to pressure: target pressure must be finite and > 0 Pa (got " << target_pressure << ")";
  else if (!std::isfinite(relative_tolerance) || !(relative_tolerance > 0.0 && relative_tolerance < 1.0))
    s << "compress to pressure: relative tolerance must be in (0, 1) (got " << relative_tolerance << ")";
  else if (!std::isfinite(max_step) || !(max_step > 0.0))
    s << "compress to pressure: max step must be finite and > 0 (got " << max_step << ")";
  else if (max_minimizations <= 0)
    s << "compress to pressure: max minimizations must be > 0 (got " << max_minimizations << ")";
  else
    return CheckCommon(law, minimizer, "compress to pressure", why);
  return Fail(why, s.str());
}

std::string CompressionSummary::BriefReport() const {
  char stress_part[160];
  if (!shear_plane.empty()) {
    const int a = shear_plane[0] - 'x', b = shear_plane[1] - 'x';
    std::snprintf(stress_part, sizeof stress_part, "gamma_%s = %.6e, tau_%s = -sigma_%s = %.9g Pa, p = %.9g Pa",
                  shear_plane.c_str(), shear_strain, shear_plane.c_str(), shear_plane.c_str(), -stress(a, b), pressure);
  } else if (uniaxial)
    std::snprintf(stress_part, sizeof stress_part,
                  "sigma_zz = %.9g Pa (sigma_xx %.6g, sigma_yy %.6g, p %.6g Pa), eps_zz = %.6e", stress(2, 2),
                  stress(0, 0), stress(1, 1), pressure, strain_zz);
  else
    std::snprintf(stress_part, sizeof stress_part, "p = %.9g Pa", pressure);
  char buf[768];
  std::snprintf(buf, sizeof buf,
                "%s%s: %s; phi %.6f -> %.10f, %s, z = %.4f (non-rattlers %.4f, "
                "rattlers %.2f %%, excess %ld), residual %.2g, %lld minimisations, %lld "
                "iterations, %.2f s",
                shear_plane.empty() ? "compress" : "shear", uniaxial ? " (uniaxial)" : "", TerminationName(termination),
                phi_initial, phi, stress_part,
                z_mean, z_nonrattler, 100.0 * rattler_fraction, isostatic_excess, residual,
                static_cast<long long>(minimizations), static_cast<long long>(iterations), wall_seconds);
  return buf;
}

// ----------------------------------------------------------------------------- simple shear
bool SimpleShearOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (plane != "yz" && plane != "xz" && plane != "xy")
    s << "simple shear: plane must be yz, xz or xy (got '" << plane << "')";
  else if (!std::isfinite(strain) || strain == 0.0 || std::fabs(strain) > 1.0)
    s << "simple shear: strain must be nonzero with |strain| <= 1 (got " << strain << ")";
  else if (steps < 1 || steps > 1000000)
    s << "simple shear: steps must be in [1, 10^6] (got " << steps << ")";
  else if (minimizer.relax_cell != MinimizerOptions::CellRelax::kIsotropic)
    s << "simple shear: the cell is prescribed (the minimiser may not relax it)";
  else {
    std::string w;
    if (!CheckCommon(law, minimizer, "simple shear", &w)) {
      if (why) *why = w;
      return false;
    }
    return true;
  }
  if (why) *why = s.str();
  return false;
}

CompressionSummary ShearSimple(const SimpleShearOptions& options, State& state, Reporter* reporter) {
  const Clock::time_point t0 = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  const double phi0 = CheckProtocolInput(state, options.law, options.refuse_large_input_overlap, "simple shear");
  const int a = options.plane[0] - 'x', b = options.plane[1] - 'x';
  CompressionSummary sum;
  sum.phi_initial = phi0;
  sum.shear_plane = options.plane;
  sum.termination = Termination::kConverged;
  Packing& p = state.packing;
  std::ostringstream msg;
  const int n = options.steps;
  double gamma = 0.0;
  for (int k = 1; k <= n; ++k) {
    const double target = options.strain * k / n, dg = target - gamma;
    // F = I + dg e_a e_b^T on the cell (row a += dg row b) and on every grain.
    Mat3 h = p.box.h();
    h.row(a) += dg * h.row(b);
    // Fold a tilt beyond half its edge back by a lattice vector (c -= k b, c -= k a, b -= k a).
    auto fold = [&h](int col, int by) {
      const double f = std::nearbyint(h(by, col) / h(by, by));
      if (f != 0.0) h.col(col) -= f * h.col(by);
    };
    fold(2, 1);
    fold(2, 0);
    fold(1, 0);
    for (Vec3& x : p.position) x[a] += dg * x[b];
    p.box = Box::FromMatrix(h);
    gamma = target;
    const MinimizerSummary m = MinimizeHere(options.minimizer, options.law, p, reporter, &sum);
    sum.history.back().strain = gamma;
    sum.shear_strain = gamma;
    if (m.termination != Termination::kConverged) {
      sum.termination = m.termination;
      msg << "minimisation at gamma_" << options.plane << " = " << gamma << " (step " << k << "/" << n
          << ") did not converge: " << m.message;
      break;
    }
    char line[200];
    std::snprintf(line, sizeof line, "step %d/%d: gamma_%s %.6e, tau %.6g Pa, p %.6g Pa, residual %.2g", k, n,
                  options.plane.c_str(), gamma, -m.stress(a, b), m.pressure, m.residual);
    if (!StepReported(reporter, "shear", k, n, line, &sum, msg)) break;
  }
  Finish(options.law, options.minimizer, state, &sum);
  if (sum.termination == Termination::kConverged)
    msg << "sheared to gamma_" << options.plane << " = " << sum.shear_strain << " in " << n << " steps, tau = "
        << -sum.stress(a, b) << " Pa, p = " << sum.pressure << " Pa" << (sum.unjammed ? " (unjammed)" : "");
  msg << OverlapNote(sum.max_overlap, options.law);
  sum.message = msg.str();
  sum.wall_seconds = Since(t0);
  return sum;
}

// ----------------------------------------------------------------------------- to phi
CompressionSummary CompressToPhi(const CompressToPhiOptions& options, State& state, Reporter* reporter) {
  const Clock::time_point t0 = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  const double phi0 = CheckProtocolInput(state, options.law, options.refuse_large_input_overlap, "compress to phi");
  CompressionSummary sum;
  sum.phi_initial = phi0;
  // Negative: a decompression, in the same affine steps (below phi_c the packing unjams).
  const double dphi = options.target_phi - phi0;
  const int n = options.steps > 0 ? options.steps
                                  : static_cast<int>(std::ceil(std::abs(dphi) / options.max_step - 1e-9));
  Packing& p = state.packing;
  sum.termination = Termination::kConverged;
  std::ostringstream msg;
  for (int k = (n > 0 ? 1 : 0); k <= n; ++k) {
    if (n > 0) ScaleToPhi(p, k == n ? options.target_phi : phi0 + dphi * k / n);
    const MinimizerSummary m = MinimizeHere(options.minimizer, options.law, p, reporter, &sum);
    if (m.termination != Termination::kConverged) {
      sum.termination = m.termination;
      msg << "minimisation at phi = " << p.PackingFraction() << " (step " << k << "/" << n
          << ") did not converge: " << m.message;
      break;
    }
    char line[160];
    std::snprintf(line, sizeof line, "step %d/%d: phi %.8f, p %.6g Pa, residual %.2g", k, n,
                  p.PackingFraction(), m.pressure, m.residual);
    if (!StepReported(reporter, "compress", k, n, line, &sum, msg)) break;
  }
  Finish(options.law, options.minimizer, state, &sum);
  if (sum.termination == Termination::kConverged)
    msg << "reached phi = " << sum.phi << " in " << n << " affine steps, p = " << sum.pressure << " Pa"
        << (sum.unjammed ? " (unjammed)" : "");
  msg << OverlapNote(sum.max_overlap, options.law);
  sum.message = msg.str();
  sum.wall_seconds = Since(t0);
  return sum;
}

// ------------------------------------------------------------- to a target stress (shared)
namespace {

// Affine estimate of the strain delta/(2R) of a contact carrying the mean force of an isotropic
// pressure p from zero (six contacts per grain, p = 6 phi F(delta) / (4 pi R^2)); only used to
// size first steps.
double AffineStrain(const ContactLaw& law, double R, double p, double phi) {
  if (!(p > 0.0)) return 0.0;
  const double F = p * 4.0 * M_PI * R * R / (6.0 * phi);
  if (law.kind == ContactLaw::kHertz) {
    const double estar = EffectiveYoungModulus(law.material);
    const double delta = std::pow(F / ((4.0 / 3.0) * estar * std::sqrt(R / 2.0)), 2.0 / 3.0);
    return delta / (2.0 * R);
  }
  return std::pow(F * 2.0 * R / law.epsilon, 1.0 / (law.alpha - 1.0));
}

// The one-parameter family of affine deformations a target search moves along, and the stress
// it measures. The control x increases with compression.
struct Control {
  const char* target = "";    // the target's name in messages: "pressure", "sigma_zz"
  const char* quantity = "";  // the measured stress's symbol: "p", "sigma_zz"
  std::string range;          // the allowed range, in words ("phi in [0.05, 0.9]")
  double x_min = 0.0, x_max = 0.0;
  double x_scale = 0.0;       // x is resolved to 4e-16 * max(|x|, x_scale)
  double max_step = 0.0;      // largest |change of x| in one bracketing step
  std::function<double(const Packing&)> get;        // x of a packing
  std::function<void(Packing&, double)> apply;      // deform a packing affinely to x
  std::function<double(const MinimizerSummary&)> measure;  // [Pa]
  // Estimated |change of x| from a point at x measuring m to the target (clamped by the caller).
  std::function<double(double m, double x)> first_step;
  // Affine dy/dx for a point at x (0 if unknown); stiffer than the relaxed packing.
  std::function<double(double x)> affine_slope;
  std::function<std::string(const Packing&)> where;  // "phi = 0.64", for messages
};

struct Sample {
  double x = 0.0, m = 0.0, g = 0.0;  // control, measured stress [Pa], g = y(m) - y(target)
  bool jammed = false;               // the minimisation did not end unjammed and m > 0
  Packing packing;
};

// Bracket + root find of m(x) = target from state.packing (see protocols.h). `sum` comes with
// the protocol's own fields set; the caller validated the options and the input.
CompressionSummary SolveForTarget(const Control& c, double target, double tolerance, int max_minimizations,
                                  const ContactLaw& law, const MinimizerOptions& minimizer, State& state,
                                  Reporter* reporter, CompressionSummary sum, Clock::time_point t0) {
  const double expo = 1.0 / ((law.kind == ContactLaw::kHertz ? 2.5 : law.alpha) - 1.0);
  auto Y = [&](double m) { return m > 0.0 ? std::pow(m, expo) : 0.0; };
  const double yt = Y(target);
  auto Resolution = [&](double x) { return std::max(std::abs(x), c.x_scale); };

  std::ostringstream msg;
  auto done = [&](Termination t, const Packing& best) {
    sum.termination = t;
    state.packing = best;
    Finish(law, minimizer, state, &sum);
    msg << OverlapNote(sum.max_overlap, law);
    sum.message = msg.str();
    sum.wall_seconds = Since(t0);
    return sum;
  };

  // Minimise a copy of `from` deformed to x; false (and the summary set up) if it did not converge.
  MinimizerSummary last;
  auto Try = [&](const Packing& from, double x, Sample* out) {
    out->packing = from;
    if (x != c.get(out->packing)) c.apply(out->packing, x);
    last = MinimizeHere(minimizer, law, out->packing, reporter, &sum);
    out->x = c.get(out->packing);
    out->m = c.measure(last);
    // A minimisation that stalls on a hypostatic network (N_c < 3 (N' - 1) + 1 among
    // non-rattlers) is a packing still unjamming, critically slowly, just below jamming: its
    // equilibrium stress is 0. Count it as such instead of failing.
    bool hypostatic = false;
    if (last.termination == Termination::kFailure && last.stalled) {
      ContactNetworkOptions co;
      co.gap_tolerance = 0.0;
      if (FindContacts(out->packing, co).isostatic_excess < 0) {
        hypostatic = true;
        out->m = 0.0;
        ++sum.hypostatic_stalls;
        last.termination = Termination::kConverged;
        last.unjammed = true;
      }
    }
    out->g = Y(out->m) - yt;
    out->jammed = !last.unjammed && out->m > 0.0;
    if (hypostatic) {
      sum.history.back().pressure = 0.0;
      sum.history.back().stress = Mat3::Zero();
    }
    if (last.termination != Termination::kConverged) {
      msg << "minimisation at " << c.where(out->packing) << " did not converge: " << last.message;
      return false;
    }
    char line[200];
    std::snprintf(line, sizeof line, "%s: %s %.9g Pa (target %.9g), residual %.2g",
                  c.where(out->packing).c_str(), c.quantity, out->m, target, last.residual);
    if (!Progressed(reporter, "compress", -1.0, line)) {
      last.termination = Termination::kUserStopped;
      msg << "stopped by the reporter at " << c.where(out->packing);
      return false;
    }
    return true;
  };
  auto Hit = [&](const Sample& s) { return std::abs(s.m - target) <= tolerance * target; };
  auto Budget = [&]() { return sum.minimizations >= max_minimizations; };
  auto Closer = [&](const Sample& a, const Sample& b) -> const Packing& {
    return std::abs(a.m - target) < std::abs(b.m - target) ? a.packing : b.packing;
  };

  Sample cur;
  if (!Try(state.packing, c.get(state.packing), &cur)) return done(last.termination, cur.packing);
  if (Hit(cur)) {
    msg << "input already at the target " << c.target;
    return done(Termination::kConverged, cur.packing);
  }

  // Bracket: lo has m < target, hi has m > target.
  Sample lo, hi;
  const bool up = cur.g < 0.0;
  {
    const double sgn = up ? 1.0 : -1.0;
    double step = c.first_step(cur.m, cur.x);
    step = std::clamp(step, 1e-9 * Resolution(cur.x), c.max_step);
    Sample prev = cur;
    bool have_prev2 = false;
    Sample prev2;
    for (;;) {
      if (Budget()) {
        msg << "minimisation budget exhausted while bracketing the target " << c.target << " ("
            << c.where(prev.packing) << ", " << c.quantity << " = " << prev.m << " Pa)";
        return done(Termination::kMinimizationBudget, prev.packing);
      }
      const double x = prev.x + sgn * step;
      if (x > c.x_max || x < c.x_min) {
        msg << "the target " << c.target << " is not reached for " << c.range << " (last " << c.quantity
            << " = " << prev.m << " Pa at " << c.where(prev.packing) << ")";
        return done(Termination::kFailure, prev.packing);
      }
      Sample s;
      if (!Try(prev.packing, x, &s)) return done(last.termination, s.packing);
      if (Hit(s)) {
        msg << "hit the target " << c.target << " while bracketing";
        return done(Termination::kConverged, s.packing);
      }
      if ((s.g > 0.0) == up) {  // crossed the target
        if (up) {
          lo = std::move(prev);
          hi = std::move(s);
        } else {
          hi = std::move(prev);
          lo = std::move(s);
        }
        break;
      }
      // Not yet: extrapolate y linearly through the last two points where both respond,
      // else double the step.
      prev2 = std::move(prev);
      have_prev2 = true;
      prev = std::move(s);
      double next = 2.0 * step;
      if (have_prev2 && prev.m > 0.0 && prev2.m > 0.0 && prev.g != prev2.g) {
        const double slope = (prev.g - prev2.g) / (prev.x - prev2.x);
        const double guess = -prev.g / slope;  // change of x to the target from prev
        if (guess * sgn > 0.0) next = std::min(4.0 * step, 1.2 * std::abs(guess));
      }
      step = std::min(std::max(next, 1e-12), c.max_step);
    }
  }

  // Root of g in [lo, hi]. First choice: the linear model of y through the two jammed points
  // closest to the target (y is ~linear in x above jamming), or through the one jammed point
  // with the affine slope dy/dx (stiffer than the relaxed packing, so the estimate falls on
  // that point's side of the target). Otherwise, or when the closest |g| has not halved in three
  // evaluations, Illinois regula falsi / bisection.
  std::vector<std::pair<double, double>> jammed;  // (x, g) of jammed samples
  for (const Sample* s : {&lo, &hi})
    if (s->jammed) jammed.emplace_back(s->x, s->g);
  const double affine_slope = c.affine_slope(hi.x);
  double glo = lo.g, ghi = hi.g;
  int side = 0;
  std::vector<double> best_g;
  for (;;) {
    if (Budget()) {
      msg << "minimisation budget exhausted: " << c.quantity << " in [" << lo.m << ", " << hi.m
          << "] Pa between " << c.where(lo.packing) << " and " << c.where(hi.packing);
      return done(Termination::kMinimizationBudget, Closer(lo, hi));
    }
    const double w = hi.x - lo.x;
    if (!(w > 4e-16 * Resolution(hi.x))) {
      msg << c.quantity << " jumps across the target at " << c.where(lo.packing) << " (from " << lo.m
          << " to " << hi.m << " Pa within round-off of the deformation: a rearrangement); returning the "
          << "closer end";
      return done(Termination::kFailure, Closer(lo, hi));
    }
    // Slow: the closest approach to the target has not halved over the last three points.
    best_g.push_back(std::min(std::abs(lo.g), std::abs(hi.g)));
    const bool slow = best_g.size() > 3 && best_g.back() > 0.5 * best_g[best_g.size() - 4];
    double x = std::numeric_limits<double>::quiet_NaN();
    if (!slow && !jammed.empty()) {
      std::sort(jammed.begin(), jammed.end(), [](const auto& a, const auto& b) {
        return std::abs(a.second) < std::abs(b.second);
      });
      if (jammed.size() >= 2 && jammed[0].first != jammed[1].first && jammed[0].second != jammed[1].second) {
        const double slope = (jammed[1].second - jammed[0].second) / (jammed[1].first - jammed[0].first);
        if (slope > 0.0) x = jammed[0].first - jammed[0].second / slope;
      } else if (affine_slope > 0.0) {
        x = jammed[0].first - jammed[0].second / affine_slope;
      }
    }
    if (!(x > lo.x && x < hi.x)) {
      x = slow ? 0.5 * (lo.x + hi.x) : (lo.x * ghi - hi.x * glo) / (ghi - glo);
      if (!(x > lo.x && x < hi.x)) x = 0.5 * (lo.x + hi.x);
    }
    x = std::clamp(x, lo.x + 1e-6 * w, hi.x - 1e-6 * w);
    // Start from the jammed upper end when there is one: decompressing a jammed packing a little
    // stays in its basin, while re-jamming an unjammed one near jamming is critically slow.
    const Sample& from = hi.jammed ? hi : ((x - lo.x < hi.x - x) ? lo : hi);
    Sample s;
    if (!Try(from.packing, x, &s)) return done(last.termination, s.packing);
    if (Hit(s)) {
      msg << "reached " << c.quantity << " = " << s.m << " Pa (target " << target << ", tolerance "
          << tolerance << ") at " << c.where(s.packing);
      return done(Termination::kConverged, s.packing);
    }
    if (s.jammed) jammed.emplace_back(s.x, s.g);
    if (s.g < 0.0) {
      lo = std::move(s);
      glo = lo.g;
      if (side == -1) ghi *= 0.5;
      side = -1;
    } else {
      hi = std::move(s);
      ghi = hi.g;
      if (side == +1) glo *= 0.5;
      side = +1;
    }
  }
}

}  // namespace

// ------------------------------------------------------------------------ to pressure
CompressionSummary CompressToPressure(const CompressToPressureOptions& options, State& state,
                                      Reporter* reporter) {
  const Clock::time_point t0 = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  const double phi0 = CheckProtocolInput(state, options.law, options.refuse_large_input_overlap, "compress to pressure");
  const ContactLaw& law = options.law;
  const double pt = options.target_pressure;
  const double R = state.packing.MeanRadius();
  const double expo = 1.0 / ((law.kind == ContactLaw::kHertz ? 2.5 : law.alpha) - 1.0);
  const double yt = std::pow(pt, expo);

  // Control: phi, isotropic affine scaling. Affine response: each contact strain delta/(2R) is
  // a third of the volumetric strain dphi/phi.
  Control c;
  c.target = "pressure";
  c.quantity = "p";
  std::ostringstream range;
  range << "phi in [0.05, " << kMaxProtocolPhi << "]";
  c.range = range.str();
  c.x_min = 0.05;
  c.x_max = kMaxProtocolPhi;
  c.x_scale = 0.0;
  c.max_step = options.max_step;
  c.get = [](const Packing& p) { return p.PackingFraction(); };
  c.apply = [](Packing& p, double phi) { ScaleToPhi(p, phi); };
  c.measure = [](const MinimizerSummary& m) { return m.pressure; };
  c.first_step = [&](double p, double phi) {
    return std::abs(AffineStrain(law, R, pt, phi) - AffineStrain(law, R, p, phi)) * 3.0 * phi;
  };
  c.affine_slope = [&](double phi) {
    const double e = AffineStrain(law, R, pt, phi);
    return e > 0.0 ? yt / (3.0 * phi * e) : 0.0;
  };
  c.where = [](const Packing& p) {
    std::ostringstream s;
    s << "phi = " << p.PackingFraction();
    return s.str();
  };

  CompressionSummary sum;
  sum.phi_initial = phi0;
  if (options.relax_box) {
    // One minimisation of the enthalpy U + p_t V over positions and box size, from the affine
    // estimate of the target's phi (at most max_step away).
    const double p_in = Evaluate(state.packing, law).pressure;
    if (!(std::abs(p_in - pt) <= options.relative_tolerance * pt)) {
      Packing trial = state.packing;
      const double step = std::min(c.first_step(p_in, phi0), options.max_step);
      ScaleToPhi(trial, std::clamp(phi0 + (p_in < pt ? step : -step), c.x_min, c.x_max));
      MinimizerOptions mo = options.minimizer;
      mo.target_pressure = pt;
      // A relaxed cell shape at a target pressure: all six strains (the volume follows p).
      if (mo.relax_cell != MinimizerOptions::CellRelax::kIsotropic) mo.relax_cell = MinimizerOptions::CellRelax::kAll;
      mo.pressure_tolerance = options.relative_tolerance;
      mo.max_phi = c.x_max;
      const MinimizerSummary m = MinimizeHere(mo, law, trial, reporter, &sum);
      state.packing = trial;
      // Ends the protocol at the minimised state (Finish: the figures of the final packing).
      auto end = [&](Termination t, const std::string& message, bool overlap_note) {
        sum.termination = t;
        Finish(law, options.minimizer, state, &sum);
        sum.message = overlap_note ? message + OverlapNote(sum.max_overlap, law) : message;
        sum.wall_seconds = Since(t0);
        return sum;
      };
      const bool hit = m.termination == Termination::kConverged && std::abs(m.pressure - pt) <= options.relative_tolerance * pt;
      if (hit) return end(Termination::kConverged, "enthalpy minimisation at the target pressure: " + m.message, true);
      if (m.termination == Termination::kUserStopped || m.termination == Termination::kWallBudget)
        return end(m.termination, "enthalpy minimisation at the target pressure stopped: " + m.message, true);
      // Not converged: bracket phi from where it got to (the minimiser returns its best point).
      char line[300];
      std::snprintf(line, sizeof line, "enthalpy minimisation did not converge (%s); bracketing phi from phi = %.9g",
                    m.message.c_str(), trial.PackingFraction());
      if (!Progressed(reporter, "compress", -1.0, line))
        return end(Termination::kUserStopped, "stopped by the reporter after the enthalpy minimisation", false);
    }
  }
  return SolveForTarget(c, pt, options.relative_tolerance, options.max_minimizations, law, options.minimizer,
                        state, reporter, std::move(sum), t0);
}

// ------------------------------------------------------------------------ uniaxial
void ScaleZTo(Packing& packing, double lz) {
  if (!(lz > 0.0) || !std::isfinite(lz)) throw Error("scale z: the box height must be finite and > 0 [m]");
  if (!packing.box.IsOrthorhombic()) throw Error("scale z: only orthorhombic boxes are supported");
  Mat3 h = packing.box.h();
  const double s = lz / h(2, 2);
  h(2, 2) = lz;
  packing.box = Box::FromMatrix(h);
  for (Vec3& x : packing.position) x.z() *= s;
}

bool CompressUniaxialOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (!std::isfinite(target_sigma_zz) || !(target_sigma_zz > 0.0))
    s << "compress uniaxial: target sigma_zz must be finite and > 0 Pa (got " << target_sigma_zz << ")";
  else if (!std::isfinite(relative_tolerance) || !(relative_tolerance > 0.0 && relative_tolerance < 1.0))
    s << "compress uniaxial: relative tolerance must be in (0, 1) (got " << relative_tolerance << ")";
  else if (!std::isfinite(max_strain_step) || !(max_strain_step > 0.0 && max_strain_step < 0.5))
    s << "compress uniaxial: max strain step must be in (0, 0.5) (got " << max_strain_step << ")";
  else if (max_minimizations <= 0)
    s << "compress uniaxial: max minimizations must be > 0 (got " << max_minimizations << ")";
  else
    return CheckCommon(law, minimizer, "compress uniaxial", why);
  return Fail(why, s.str());
}

CompressionSummary CompressUniaxial(const CompressUniaxialOptions& options, State& state, Reporter* reporter) {
  const Clock::time_point t0 = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (!state.packing.box.IsOrthorhombic())
    throw Error("compress uniaxial: only orthorhombic boxes are supported (the protocol strains z alone)");
  const double phi0 = CheckProtocolInput(state, options.law, options.refuse_large_input_overlap, "compress uniaxial");
  const ContactLaw& law = options.law;
  const double st = options.target_sigma_zz;
  const double R = state.packing.MeanRadius();
  const double lz0 = state.packing.box.h()(2, 2);
  const double alpha = law.kind == ContactLaw::kHertz ? 2.5 : law.alpha;
  const double yt = std::pow(st, 1.0 / (alpha - 1.0));
  // Affine response of an isotropic network to a uniaxial strain eps from zero force: a contact
  // along n is strained by eps n_z^2, so sigma_zz = (N_c/V) F(eps r) r <n_z^(2 alpha)> =
  // 3/(2 alpha + 1) of the pressure of an isotropic contact strain eps. Hence eps for sigma_zz
  // is the isotropic contact strain for p = (2 alpha + 1)/3 sigma_zz (2 sigma_zz for Hertz).
  const double f = (2.0 * alpha + 1.0) / 3.0;
  auto Phi = [=](double eps) { return phi0 / (1.0 - eps); };

  Control c;
  c.target = "sigma_zz";
  c.quantity = "sigma_zz";
  // phi = phi0 Lz0 / Lz = phi0 / (1 - eps), so phi in [0.05, 0.9] bounds eps.
  c.x_min = 1.0 - phi0 / 0.05;
  c.x_max = 1.0 - phi0 / kMaxProtocolPhi;
  std::ostringstream range;
  range << "phi in [0.05, " << kMaxProtocolPhi << "] (strain eps_zz in [" << c.x_min << ", " << c.x_max << "])";
  c.range = range.str();
  c.x_scale = 1.0;  // Lz ~ Lz0 is resolved to eps * Lz0
  c.max_step = options.max_strain_step;
  c.get = [=](const Packing& p) { return 1.0 - p.box.h()(2, 2) / lz0; };
  c.apply = [=](Packing& p, double eps) { ScaleZTo(p, lz0 * (1.0 - eps)); };
  c.measure = [](const MinimizerSummary& m) { return m.stress(2, 2); };
  c.first_step = [&](double m, double eps) {
    return std::abs(AffineStrain(law, R, f * st, Phi(eps)) - AffineStrain(law, R, f * m, Phi(eps)));
  };
  c.affine_slope = [&](double eps) {
    const double e = AffineStrain(law, R, f * st, Phi(eps));
    return e > 0.0 ? yt / e : 0.0;
  };
  c.where = [=](const Packing& p) {
    std::ostringstream s;
    s << "Lz = " << p.box.h()(2, 2) << " m (eps_zz = " << 1.0 - p.box.h()(2, 2) / lz0
      << ", phi = " << p.PackingFraction() << ")";
    return s.str();
  };

  CompressionSummary sum;
  sum.phi_initial = phi0;
  sum.uniaxial = true;
  sum = SolveForTarget(c, st, options.relative_tolerance, options.max_minimizations, law, options.minimizer,
                       state, reporter, std::move(sum), t0);
  sum.strain_zz = 1.0 - state.packing.box.h()(2, 2) / lz0;
  return sum;
}

nlohmann::json CompressionJson(const CompressionSummary& s) {
  nlohmann::json j;
  j["phi_initial"] = s.phi_initial;  // the input's
  j["phi"] = s.phi;
  j["pressure"] = s.pressure;
  nlohmann::json sig = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) sig.push_back({s.stress(r, 0), s.stress(r, 1), s.stress(r, 2)});
  j["sigma"] = sig;
  j["energy"] = s.energy;
  j["contacts"] = s.contacts;
  j["z_mean"] = s.z_mean;
  j["z_nonrattler"] = s.z_nonrattler;
  j["rattler_fraction"] = s.rattler_fraction;
  j["isostatic_excess"] = s.isostatic_excess;
  j["residual_force"] = s.residual;
  j["unjammed"] = s.unjammed;
  j["max_overlap"] = s.max_overlap;
  j["iterations"] = s.iterations;
  j["minimizations"] = s.minimizations;
  j["wall_seconds"] = s.wall_seconds;
  j["minimize_seconds"] = s.minimize_seconds;
  j["termination"] = TerminationName(s.termination);
  j["message"] = s.message;
  if (s.uniaxial) j["strain_zz"] = s.strain_zz;  // 1 - Lz/Lz0, compressive positive
  j["phi_c"] = nullptr;  // not located by these protocols
  return j;
}

nlohmann::json ShearJson(const CompressionSummary& s, const SimpleShearOptions& so) {
  nlohmann::json steps = nlohmann::json::array();
  for (const CompressionPoint& pt : s.history) {
    nlohmann::json sig = nlohmann::json::array();
    for (int r = 0; r < 3; ++r) sig.push_back({pt.stress(r, 0), pt.stress(r, 1), pt.stress(r, 2)});
    steps.push_back({{"gamma", pt.strain}, {"sigma", sig}, {"pressure", pt.pressure}, {"residual_force", pt.residual},
                     {"termination", TerminationName(pt.termination)}});
  }
  return {{"plane", so.plane}, {"strain", s.shear_strain}, {"steps", steps}};
}

}  // namespace jampack
