// FIRE 2.0 and NLopt L-BFGS energy minimisation (see minimizer.h for units and criteria).
//
// L-BFGS notes (NLopt 2.7, Luksan's PLIS code behind nlopt::LD_LBFGS):
//  - it stops with NLOPT_SUCCESS when every gradient component is below a hard-coded 1e-8, and
//    its first line-search trial is the full step r = 1 along -g. We therefore optimise over
//    scaled variables y = G x with objective G^2 U (G = 1e-5 / (tol <F_n>)): the first step is
//    dx = F (a Newton step for unit stiffness, the reduced force unit) and the 1e-8 test means
//    max |F| < 1e-3 tol <F_n>, i.e. never before our own criterion;
//  - its line search compares energies. Once the residual is below ~1e-7 the energy changes of
//    a step drop under the round-off of U itself (dU ~ N r^2 <F> <delta> vs eps sqrt(N_c) U),
//    and NLopt ends (roundoff-limited, xtol/ftol, or a failed line search). We then restart it
//    from the best point with the energy replaced by its force path integral, accumulated by
//    the trapezoidal rule between successive evaluations (exact to O(|dx|^3), and all the
//    line search needs; the same idea as LAMMPS' force-based "quadratic" line search);
//  - exceptions thrown by our callback would be swallowed by nlopt.hpp (mapped to a generic
//    "nlopt failure"): the callback catches everything, stores it, forces a stop and the
//    exception is rethrown after optimize() returns.
#include "jampack/soft/minimizer.h"

#include "jampack/core/error.h"
#include "jampack/neighbor/verlet_list.h"

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <sstream>

namespace jampack {

const char* MethodName(MinimizerOptions::Method m) {
  switch (m) {
    case MinimizerOptions::Method::kFire: return "FIRE";
    case MinimizerOptions::Method::kLbfgs: return "L-BFGS";
  }
  return "unknown";
}

bool MinimizerOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  const FireParameters& f = fire;
  if (method != Method::kFire && method != Method::kLbfgs)
    s << "minimizer: unknown method " << static_cast<int>(method);
  else if (!std::isfinite(force_tolerance) || !(force_tolerance > 0.0))
    s << "minimizer: force tolerance must be finite and > 0 (got " << force_tolerance << ")";
  else if (max_iterations <= 0)
    s << "minimizer: max iterations must be > 0 (got " << max_iterations << ")";
  else if (!std::isfinite(max_wall_seconds) || max_wall_seconds < 0.0)
    s << "minimizer: wall budget must be finite and >= 0 s (got " << max_wall_seconds << ")";
  else if (!std::isfinite(unjammed_energy) || unjammed_energy < 0.0)
    s << "minimizer: unjammed energy threshold must be finite and >= 0 (got " << unjammed_energy << ")";
  else if (stall_iterations <= 0)
    s << "minimizer: stall iterations must be > 0 (got " << stall_iterations << ")";
  else if (!std::isfinite(roundoff_factor) || !(roundoff_factor >= 1.0))
    s << "minimizer: round-off factor must be finite and >= 1 (got " << roundoff_factor << ")";
  else if (floor_patience <= 0)
    s << "minimizer: floor patience must be > 0 (got " << floor_patience << ")";
  else if (!std::isfinite(verlet_skin) || !(verlet_skin > 0.0))
    s << "minimizer: Verlet skin must be finite and > 0 mean radii (got " << verlet_skin << ")";
  else if (!(f.dt_min > 0.0 && f.dt_min <= f.dt_start && f.dt_start <= f.dt_max) || !std::isfinite(f.dt_max))
    s << "minimizer: FIRE time steps must satisfy 0 < dt_min <= dt_start <= dt_max < inf (got "
      << f.dt_min << ", " << f.dt_start << ", " << f.dt_max << ")";
  else if (f.n_delay < 0)
    s << "minimizer: FIRE n_delay must be >= 0 (got " << f.n_delay << ")";
  else if (!(f.f_inc >= 1.0) || !std::isfinite(f.f_inc))
    s << "minimizer: FIRE f_inc must be >= 1 (got " << f.f_inc << ")";
  else if (!(f.f_dec > 0.0 && f.f_dec < 1.0))
    s << "minimizer: FIRE f_dec must be in (0, 1) (got " << f.f_dec << ")";
  else if (!(f.alpha_start > 0.0 && f.alpha_start < 1.0))
    s << "minimizer: FIRE alpha_start must be in (0, 1) (got " << f.alpha_start << ")";
  else if (!(f.f_alpha > 0.0 && f.f_alpha <= 1.0))
    s << "minimizer: FIRE f_alpha must be in (0, 1] (got " << f.f_alpha << ")";
  else if (f.max_uphill <= 0)
    s << "minimizer: FIRE max_uphill must be > 0 (got " << f.max_uphill << ")";
  else if (!std::isfinite(f.max_displacement) || !(f.max_displacement > 0.0))
    s << "minimizer: FIRE max displacement must be finite and > 0 (got " << f.max_displacement << ")";
  else if (lbfgs_memory <= 0)
    s << "minimizer: L-BFGS memory must be > 0 (got " << lbfgs_memory << ")";
  else if (lbfgs_max_restarts < 0)
    s << "minimizer: L-BFGS max restarts must be >= 0 (got " << lbfgs_max_restarts << ")";
  else if (report_every <= 0)
    s << "minimizer: report_every must be > 0 (got " << report_every << ")";
  else
    return true;
  if (why) *why = s.str();
  return false;
}

std::string MinimizerSummary::BriefReport() const {
  char buf[640];
  std::snprintf(buf, sizeof buf,
                "minimize (%s): %s%s%s; %lld iterations, %lld evaluations, E = %.10g J, "
                "residual %.3g (floor %.2g), %zu contacts, p = %.6g Pa, %.2f s",
                MethodName(method), TerminationName(termination), unjammed ? ", unjammed" : "",
                roundoff_limited ? ", round-off limited" : "", static_cast<long long>(iterations),
                static_cast<long long>(evaluations), energy, residual, roundoff_floor, contacts,
                pressure, wall_seconds);
  return buf;
}

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kEps = std::numeric_limits<double>::epsilon();

double Seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The law in units of length l and force f0 (energy f0 l).
ContactLaw ReducedLaw(const ContactLaw& law, double l, double f0) {
  ContactLaw r = law;
  if (law.kind == ContactLaw::kHertz)
    r.material.shear_modulus = law.material.shear_modulus * l * l / f0;  // E* scales with G
  else
    r.epsilon = law.epsilon / (f0 * l);
  return r;
}

// One energy/force evaluation with the convergence figures (reduced units).
struct Eval {
  double energy = 0.0;
  std::vector<Vec3> force;
  std::size_t contacts = 0;
  double mean_fn = 0.0, max_f = 0.0, k_max = 0.0;
  double residual = 0.0, floor = 0.0;
  bool exact = false;  // <F_n>, k_max from a pass over the contacts (else estimated)
  bool finite = true, unjammed = false, converged = false;
};

// The reduced system the minimisers work on.
class System {
 public:
  System(const Packing& si, const ContactLaw& law, const MinimizerOptions& o) : opt_(o) {
    const std::size_t n = si.size();
    // Length unit: the power of two nearest the mean radius (exact scaling in and out).
    l_ = std::exp2(std::round(std::log2(si.MeanRadius())));
    rp_.box = Box::FromMatrix(si.box.h() / l_);
    rp_.radius.resize(n);
    rp_.position.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      rp_.radius[i] = si.radius[i] / l_;
      rp_.position[i] = si.position[i] / l_;
    }
    f_native_ = law.kind == ContactLaw::kHertz
                    ? EffectiveYoungModulus(law.material) * l_ * l_
                    : law.epsilon / l_;
    list_ = VerletList(o.verlet_skin);
    // Force unit from the mean contact stiffness of the input.
    rlaw_ = ReducedLaw(law, l_, f_native_);
    list_.Build(rp_);
    ++builds_;
    const EnergyResult r = ComputeEnergy(rp_, rlaw_, list_, true);
    double ksum = 0.0;
    for (const PairContact& c : r.contacts) ksum += c.stiffness;
    double kbar = r.contacts.empty() ? 1.0 : ksum / static_cast<double>(r.contacts.size());
    if (!std::isfinite(kbar) || !(kbar > 0.0)) kbar = 1.0;
    f0_ = f_native_ * kbar;
    rlaw_ = ReducedLaw(law, l_, f0_);
    std::string why;
    if (!rlaw_.IsValid(&why)) throw Error("minimizer: reduced contact law invalid (" + why + ")");
    Vec3 L = rp_.box.Lengths();
    box_scale_ = L.maxCoeff();
    mean_radius_ = rp_.MeanRadius();
  }

  Packing& packing() { return rp_; }
  double length_unit() const { return l_; }
  double force_unit() const { return f0_; }
  std::int64_t builds() const { return builds_; }
  std::size_t size() const { return rp_.size(); }

  // Energy and forces (ComputeEnergy), and the convergence figures. <F_n> and k_max need a
  // second pass over the pairs (with_contacts = true would give them, but building that vector
  // costs several times the energy itself at N = 1000: allocation). The pass runs only when the
  // decision needs it ("exact" evaluations: every 64th, and every one once the residual is
  // within reach of the tolerance or the floor band); in between <F_n> is estimated from the
  // virial, sum_c F_c r_c = 3 p V, as 3 p V / (N_c 2 <R>), rescaled by the ratio exact/estimate
  // of the last exact pass. Convergence and floor decisions are made on exact evaluations only.
  void Evaluate(Eval* e) {
    if (list_.Update(rp_)) ++builds_;
    EnergyResult r = ComputeEnergy(rp_, rlaw_, list_, false);
    e->energy = r.energy;
    e->force = std::move(r.force);
    e->contacts = r.n_contacts;
    double fmax2 = 0.0, xmax = box_scale_;
    bool finite = std::isfinite(r.energy);
    for (std::size_t i = 0; i < e->force.size(); ++i) {
      const double f2 = e->force[i].squaredNorm();
      if (!std::isfinite(f2)) finite = false;
      fmax2 = std::max(fmax2, f2);
      xmax = std::max(xmax, rp_.position[i].cwiseAbs().maxCoeff());
    }
    e->finite = finite;
    e->max_f = std::sqrt(fmax2);
    const double fbar_est = e->contacts > 0 ? 3.0 * r.pressure * rp_.box.Volume() /
                                                  (static_cast<double>(e->contacts) * 2.0 * mean_radius_)
                                            : 0.0;
    e->exact = want_exact_ || evaluations_ % 64 == 0;
    ++evaluations_;
    if (e->exact && e->contacts > 0) {
      double fsum = 0.0, kmax = 0.0;
      const std::vector<Vec3>& x = rp_.position;
      const std::vector<double>& R = rp_.radius;
      NormalResponse nr;
      for (const NeighborPair& pr : list_.pairs()) {
        const Vec3 d = rp_.box.MinimumImage(x[pr.j] - x[pr.i]);
        const double sum = R[pr.i] + R[pr.j];
        const double r2 = d.squaredNorm();
        if (r2 >= sum * sum) continue;
        if (!rlaw_.Evaluate(R[pr.i], R[pr.j], sum - std::sqrt(r2), &nr)) continue;
        fsum += nr.force;
        kmax = std::max(kmax, nr.stiffness);
      }
      e->mean_fn = fsum / static_cast<double>(e->contacts);
      k_max_ = kmax;
      if (fbar_est > 0.0 && e->mean_fn > 0.0) ratio_ = e->mean_fn / fbar_est;
    } else {
      e->mean_fn = fbar_est * ratio_;
    }
    e->k_max = k_max_;
    if (e->contacts > 0 && e->mean_fn > 0.0 && std::isfinite(e->mean_fn)) {
      e->residual = e->max_f / e->mean_fn;
      e->floor = kEps * xmax * k_max_ / e->mean_fn;
    } else {
      e->residual = 0.0;
      e->floor = 0.0;
    }
    const double native_energy_per_particle =
        r.energy * (f0_ / f_native_) / static_cast<double>(std::max<std::size_t>(1, size()));
    e->unjammed = finite && (e->contacts == 0 || native_energy_per_particle < opt_.unjammed_energy);
    e->converged = finite && (e->unjammed || (e->exact && e->residual < opt_.force_tolerance));
    // Next evaluation exact when the decision may be near.
    want_exact_ = e->residual < std::max(4.0 * opt_.force_tolerance, 2.0 * opt_.roundoff_factor * e->floor);
  }
 private:
  const MinimizerOptions& opt_;
  Packing rp_;
  ContactLaw rlaw_;
  VerletList list_;
  double l_ = 1.0, f0_ = 1.0, f_native_ = 1.0, box_scale_ = 1.0, mean_radius_ = 1.0;
  std::int64_t builds_ = 0, evaluations_ = 0;
  bool want_exact_ = true;
  double k_max_ = 0.0, ratio_ = 1.0;
};

// Stall and round-off floor detection. A 10 % improvement of the best residual resets the
// clock (or a 10 % energy drop, see Observe). Floor(): the residual is within twice the floor
// estimate (the rounding of ~sqrt(z) contact forces per grain, maximised over grains, easily
// reaches that), or has stayed within the floor band for
// `floor_patience` iterations (only with accept_roundoff_floor). Stalled(): no gain for
// stall_iterations.
struct StallClock {
  const MinimizerOptions* opt = nullptr;
  double mark = std::numeric_limits<double>::infinity();
  double mark_energy = std::numeric_limits<double>::infinity();
  std::int64_t mark_iteration = 0;
  // Progress is a 10 % drop of the residual or of the energy (the latter is how an unjamming
  // packing progresses: forces and <F_n> vanish together while the energy decays to 0).
  void Observe(const Eval& e, std::int64_t it) {
    if (e.residual < 0.9 * mark || e.energy < 0.9 * mark_energy) {
      mark = std::min(mark, e.residual);
      mark_energy = std::min(mark_energy, e.energy);
      mark_iteration = it;
    }
  }
  bool Floor(const Eval& e, std::int64_t it) const {
    if (!opt->accept_roundoff_floor || !e.exact || !(e.floor > 0.0)) return false;
    if (e.residual <= 2.0 * e.floor) return true;
    return mark <= opt->roundoff_factor * e.floor && it - mark_iteration > opt->floor_patience;
  }
  bool Stalled(std::int64_t it) const { return it - mark_iteration > opt->stall_iterations; }
};

// How a run ended before the common finishing step.
enum class Outcome { kConverged, kFloor, kBudget, kWall, kUser, kStalled, kUphill, kNonFinite };

bool Report(Reporter* reporter, const char* method, std::int64_t it, const Eval& e) {
  if (!reporter) return true;
  char buf[200];
  std::snprintf(buf, sizeof buf, "%s iteration %lld: residual %.3e, %zu contacts", method,
                static_cast<long long>(it), e.residual, e.contacts);
  return reporter->OnProgress(Progress{"minimize", -1.0, buf});
}

// ------------------------------------------------------------------------------------ FIRE
Outcome RunFire(System& sys, const MinimizerOptions& o, Reporter* reporter, Clock::time_point t0,
                MinimizerSummary* sum, Eval* last) {
  const FireParameters& fp = o.fire;
  std::vector<Vec3>& x = sys.packing().position;
  const std::size_t n = x.size();
  std::vector<Vec3> v(n, Vec3::Zero()), dx(n, Vec3::Zero());
  std::vector<Vec3> best_x = x;
  double best_residual = std::numeric_limits<double>::infinity();
  Eval e;
  sys.Evaluate(&e);
  ++sum->evaluations;
  *last = e;
  if (!e.finite) return Outcome::kNonFinite;
  if (e.converged) return Outcome::kConverged;
  const double energy_unit = sys.force_unit() * sys.length_unit();
  double dt = fp.dt_start, alpha = fp.alpha_start;
  int n_pos = 0, n_neg = 0;
  bool have_accepted = false;
  double last_accepted = 0.0;
  StallClock stall;
  stall.opt = &o;
  stall.Observe(e, 0);
  if (stall.Floor(e, 0)) return Outcome::kFloor;
  Outcome out = Outcome::kBudget;
  std::int64_t it = 0;
  for (it = 1; it <= o.max_iterations; ++it) {
    double P = 0.0;
    for (std::size_t i = 0; i < n; ++i) P += e.force[i].dot(v[i]);
    if (P > 0.0) {
      // Accepted step: the energy here should not exceed the previous accepted one.
      ++sum->accepted_steps;
      if (have_accepted && e.energy > last_accepted) {
        ++sum->energy_increases;
        const double rel = (e.energy - last_accepted) / std::max(std::abs(last_accepted), 1e-300);
        sum->max_energy_increase = std::max(sum->max_energy_increase, rel);
      }
      have_accepted = true;
      last_accepted = e.energy;
      if (o.record_energies) sum->energy_history.push_back(e.energy * energy_unit);
      ++n_pos;
      n_neg = 0;
      if (n_pos > fp.n_delay) {
        dt = std::min(dt * fp.f_inc, fp.dt_max);
        alpha *= fp.f_alpha;
      }
    } else {
      n_pos = 0;
      ++n_neg;
      if (n_neg > fp.max_uphill) {
        out = Outcome::kUphill;
        break;
      }
      if (!(fp.initial_delay && it < fp.n_delay)) {
        if (dt * fp.f_dec >= fp.dt_min) dt *= fp.f_dec;
        alpha = fp.alpha_start;
      }
      if (it > 1) ++sum->restarts;
      if (fp.half_step_back)
        for (std::size_t i = 0; i < n; ++i) x[i] -= 0.5 * dx[i];
      std::fill(v.begin(), v.end(), Vec3::Zero());
    }
    // Semi-implicit Euler with FIRE mixing (unit masses): v += dt F; v = (1-a) v + a |v| F/|F|.
    double v2 = 0.0, f2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      v[i] += dt * e.force[i];
      v2 += v[i].squaredNorm();
      f2 += e.force[i].squaredNorm();
    }
    const double mix = f2 > 0.0 ? alpha * std::sqrt(v2 / f2) : 0.0;
    double dmax = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      v[i] = (1.0 - alpha) * v[i] + mix * e.force[i];
      dx[i] = dt * v[i];
      dmax = std::max(dmax, dx[i].norm());
    }
    if (dmax > fp.max_displacement) {
      const double s = fp.max_displacement / dmax;
      for (Vec3& d : dx) d *= s;
    }
    for (std::size_t i = 0; i < n; ++i) x[i] += dx[i];

    sys.Evaluate(&e);
    ++sum->evaluations;
    if (!e.finite) {
      out = Outcome::kNonFinite;
      break;
    }
    if (e.converged) {
      out = Outcome::kConverged;
      break;
    }
    if (e.residual < best_residual) {
      best_residual = e.residual;
      best_x = x;
      *last = e;
    }
    stall.Observe(e, it);
    if (stall.Floor(e, it)) {
      out = Outcome::kFloor;
      break;
    }
    if (stall.Stalled(it)) {
      out = Outcome::kStalled;
      break;
    }
    if (it % o.report_every == 0) {
      if (o.max_wall_seconds > 0.0 && Seconds(t0) > o.max_wall_seconds) {
        out = Outcome::kWall;
        break;
      }
      if (!Report(reporter, "FIRE", it, e)) {
        out = Outcome::kUser;
        break;
      }
    }
  }
  sum->iterations = std::min(it, o.max_iterations);
  if (out == Outcome::kConverged) {
    *last = e;
  } else if (best_residual < std::numeric_limits<double>::infinity()) {
    x = best_x;  // the best point seen (its evaluation is in *last)
  } else {
    *last = e;
  }
  return out;
}

// ---------------------------------------------------------------------------------- L-BFGS
struct LbfgsContext {
  System* sys = nullptr;
  const MinimizerOptions* opt = nullptr;
  Reporter* reporter = nullptr;
  Clock::time_point t0;
  MinimizerSummary* sum = nullptr;
  nlopt::opt* nl = nullptr;
  double G = 1.0;          // variable scale y = G x
  bool surrogate = false;  // energy replaced by its force path integral
  // Surrogate bookkeeping: previous evaluation.
  bool have_prev = false;
  std::vector<Vec3> prev_x, prev_f;
  double prev_value = 0.0;
  // Best point seen (lowest objective within the current run; across runs by residual).
  double best_value = std::numeric_limits<double>::infinity();
  std::vector<Vec3> best_x;
  Eval best_eval;
  bool have_best = false;
  // Global best by residual (what we return on a stall).
  double global_best_residual = std::numeric_limits<double>::infinity();
  std::vector<Vec3> global_best_x;
  Eval global_best_eval;
  StallClock stall;
  bool stop = false;
  Outcome outcome = Outcome::kBudget;
  std::vector<Vec3> converged_x;
  Eval converged_eval;
  std::exception_ptr error;
};

double LbfgsObjective(unsigned n, const double* y, double* grad, void* data) {
  LbfgsContext& c = *static_cast<LbfgsContext*>(data);
  auto bail = [&]() {
    if (grad) std::fill(grad, grad + n, 0.0);
    return HUGE_VAL;
  };
  if (c.error || c.stop) {
    // Stop requested: NLopt may still finish its line search; do not evaluate any more.
    if (c.error) return bail();
    if (grad)
      for (unsigned k = 0; k < n; ++k) grad[k] = 0.0;
    return c.best_value;
  }
  try {
    System& sys = *c.sys;
    std::vector<Vec3>& x = sys.packing().position;
    const std::size_t np = x.size();
    for (std::size_t i = 0; i < np; ++i) x[i] = Vec3(y[3 * i], y[3 * i + 1], y[3 * i + 2]) / c.G;
    Eval e;
    sys.Evaluate(&e);
    ++c.sum->evaluations;
    const std::int64_t it = c.sum->evaluations;
    if (!e.finite) return bail();
    const double G2 = c.G * c.G;
    double value;
    if (c.surrogate) {
      double w = 0.0;  // work of the forces from the previous evaluation, trapezoid rule
      if (c.have_prev)
        for (std::size_t i = 0; i < np; ++i) w += 0.5 * (e.force[i] + c.prev_f[i]).dot(x[i] - c.prev_x[i]);
      value = (c.have_prev ? c.prev_value : 0.0) - G2 * w;
      c.prev_x = x;
      c.prev_f = e.force;
      c.prev_value = value;
      c.have_prev = true;
    } else {
      value = G2 * e.energy;
    }
    if (grad)
      for (std::size_t i = 0; i < np; ++i)
        for (int k = 0; k < 3; ++k) grad[3 * i + k] = -c.G * e.force[i][k];
    if (value < c.best_value) {
      c.best_value = value;
      c.best_x = x;
      c.best_eval = e;
      c.have_best = true;
    }
    if (e.residual < c.global_best_residual || c.global_best_x.empty()) {
      c.global_best_residual = e.residual;
      c.global_best_x = x;
      c.global_best_eval = e;
    }
    c.stall.Observe(e, it);
    auto request_stop = [&](Outcome o) {
      c.stop = true;
      c.outcome = o;
      c.nl->force_stop();
    };
    if (e.converged) {
      c.converged_x = x;
      c.converged_eval = e;
      request_stop(Outcome::kConverged);
    } else if (c.stall.Floor(e, it)) {
      request_stop(Outcome::kFloor);
    } else if (it >= c.opt->max_iterations) {
      request_stop(Outcome::kBudget);
    } else if (c.stall.Stalled(it)) {
      request_stop(Outcome::kStalled);
    } else if (it % c.opt->report_every == 0) {
      if (c.opt->max_wall_seconds > 0.0 && Seconds(c.t0) > c.opt->max_wall_seconds)
        request_stop(Outcome::kWall);
      else if (!Report(c.reporter, "L-BFGS", it, e))
        request_stop(Outcome::kUser);
    }
    return value;
  } catch (...) {
    c.error = std::current_exception();
    c.nl->force_stop();
    return bail();
  }
}

const char* NloptResultName(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval-reached";
    case nlopt::FTOL_REACHED: return "ftol-reached";
    case nlopt::XTOL_REACHED: return "xtol-reached";
    case nlopt::MAXEVAL_REACHED: return "maxeval-reached";
    case nlopt::MAXTIME_REACHED: return "maxtime-reached";
    case nlopt::FAILURE: return "failure";
    case nlopt::INVALID_ARGS: return "invalid-args";
    case nlopt::OUT_OF_MEMORY: return "out-of-memory";
    case nlopt::ROUNDOFF_LIMITED: return "roundoff-limited";
    case nlopt::FORCED_STOP: return "forced-stop";
    default: return "unknown";
  }
}

// One NLopt run from the current positions of sys (RAII: the nlopt::opt lives in this scope).
// Returns a description of how NLopt ended; NLopt exceptions never escape.
std::string RunNlopt(LbfgsContext& c) {
  System& sys = *c.sys;
  const std::vector<Vec3>& x = sys.packing().position;
  const std::size_t np = x.size();
  const unsigned n = static_cast<unsigned>(3 * np);
  // Scale from the current forces.
  Eval e;
  sys.Evaluate(&e);
  ++c.sum->evaluations;
  const double fbar = e.mean_fn > 0.0 ? e.mean_fn : std::max(e.max_f, 1e-300);
  c.G = 1e-5 / (c.opt->force_tolerance * fbar);
  if (!std::isfinite(c.G) || !(c.G > 0.0)) c.G = 1.0;
  c.have_prev = false;
  c.best_value = std::numeric_limits<double>::infinity();
  c.have_best = false;

  std::vector<double> y(n);
  for (std::size_t i = 0; i < np; ++i)
    for (int k = 0; k < 3; ++k) y[3 * i + k] = c.G * x[i][k];

  nlopt::opt nl(nlopt::LD_LBFGS, n);
  c.nl = &nl;
  std::string what;
  try {
    nl.set_min_objective(LbfgsObjective, &c);
    nl.set_vector_storage(static_cast<unsigned>(c.opt->lbfgs_memory));
    // Tiny positive tolerances: 0 would be replaced inside PLIS by 1e-14 (ftol) / 1e-16 (xtol);
    // with these, NLopt stops on its own only on exactly repeated values or zero steps.
    nl.set_ftol_rel(1e-300);
    nl.set_xtol_rel(1e-300);
    const std::int64_t left = c.opt->max_iterations - c.sum->evaluations;
    nl.set_maxeval(static_cast<int>(std::clamp<std::int64_t>(left + 10, 1, 2000000000)));
    if (c.opt->max_wall_seconds > 0.0)
      nl.set_maxtime(std::max(1e-3, c.opt->max_wall_seconds - Seconds(c.t0)));
    double fmin = 0.0;
    what = NloptResultName(nl.optimize(y, fmin));
  } catch (const nlopt::roundoff_limited&) {
    what = "roundoff-limited";
  } catch (const nlopt::forced_stop&) {
    what = "forced-stop";
  } catch (const std::invalid_argument& ex) {
    c.nl = nullptr;
    if (c.error) std::rethrow_exception(c.error);
    throw Error(std::string("minimizer: NLopt rejected its arguments: ") + ex.what());
  } catch (const std::bad_alloc&) {
    c.nl = nullptr;
    throw Error("minimizer: NLopt ran out of memory");
  } catch (const std::runtime_error& ex) {
    what = std::string("failure (") + ex.what() + ")";
  }
  c.nl = nullptr;
  if (c.error) std::rethrow_exception(c.error);
  return what;
}

Outcome RunLbfgs(System& sys, const MinimizerOptions& o, Reporter* reporter, Clock::time_point t0,
                 MinimizerSummary* sum, Eval* last) {
  LbfgsContext c;
  c.sys = &sys;
  c.opt = &o;
  c.reporter = reporter;
  c.t0 = t0;
  c.sum = sum;
  std::vector<Vec3>& x = sys.packing().position;
  {
    Eval e;
    sys.Evaluate(&e);
    ++sum->evaluations;
    *last = e;
    if (!e.finite) return Outcome::kNonFinite;
    if (e.converged) return Outcome::kConverged;
    c.global_best_residual = e.residual;
    c.global_best_x = x;
    c.global_best_eval = e;
    c.stall.opt = &o;
    c.stall.Observe(e, 0);
    if (c.stall.Floor(e, 0)) return Outcome::kFloor;
  }
  int runs_without_progress = 0;
  Outcome out = Outcome::kStalled;
  for (;;) {
    const double before = c.global_best_residual;
    sum->nlopt_result = RunNlopt(c);
    if (c.stop) {
      out = c.outcome;
      break;
    }
    // NLopt ended on its own. Continue from the lowest point of that run.
    if (c.have_best) x = c.best_x;
    const bool progress = c.global_best_residual < 0.1 * before;
    // The energy line search is round-off limited once a run makes no decade of progress:
    // switch to the force path integral for the remaining runs.
    if (!progress) c.surrogate = true;
    runs_without_progress = c.global_best_residual < 0.9 * before ? 0 : runs_without_progress + 1;
    if (runs_without_progress > o.lbfgs_max_restarts) {
      out = Outcome::kStalled;
      break;
    }
    if (sum->evaluations >= o.max_iterations) {
      out = Outcome::kBudget;
      break;
    }
    ++sum->restarts;
  }
  sum->iterations = sum->evaluations;
  if (out == Outcome::kConverged) {
    x = c.converged_x;
    *last = c.converged_eval;
  } else {
    x = c.global_best_x;
    *last = c.global_best_eval;
  }
  return out;
}

}  // namespace

MinimizerSummary Minimize(const MinimizerOptions& options, const ContactLaw& law, Packing& packing,
                          Reporter* reporter) {
  const Clock::time_point t0 = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (!law.IsValid(&why)) throw Error("minimizer: " + why);
  if (!packing.IsValid(&why)) throw Error("minimizer: " + why);
  if (packing.size() == 0) throw Error("minimizer: the packing has no particles");
  if (!packing.box.IsOrthorhombic()) throw Error("minimizer: only orthorhombic boxes are supported");

  MinimizerSummary sum;
  sum.method = options.method;
  System sys(packing, law, options);  // throws if the box is too small for the neighbour list
  {
    Eval e0;
    sys.Evaluate(&e0);
    sum.initial_energy = e0.energy * sys.force_unit() * sys.length_unit();
  }
  Eval last;
  Outcome out = options.method == MinimizerOptions::Method::kFire
                    ? RunFire(sys, options, reporter, t0, &sum, &last)
                    : RunLbfgs(sys, options, reporter, t0, &sum, &last);

  // Back to SI (exact: the length unit is a power of two).
  const double l = sys.length_unit();
  const std::vector<Vec3>& rx = sys.packing().position;
  for (std::size_t i = 0; i < packing.size(); ++i) packing.position[i] = rx[i] * l;
  sum.neighbor_builds = sys.builds();

  // Figures at the returned positions, in SI.
  {
    VerletList list(0.0);
    list.Build(packing);
    const EnergyResult r = ComputeEnergy(packing, law, list, true);
    sum.energy = r.energy;
    sum.pressure = r.pressure;
    sum.stress = r.stress;
    sum.contacts = r.n_contacts;
    sum.max_overlap = r.max_overlap;
    double fsum = 0.0, fmax = 0.0;
    for (const PairContact& c : r.contacts) fsum += c.normal_force;
    for (const Vec3& f : r.force) fmax = std::max(fmax, f.norm());
    sum.max_force = fmax;
    sum.mean_contact_force = r.contacts.empty() ? 0.0 : fsum / static_cast<double>(r.contacts.size());
    sum.residual = sum.mean_contact_force > 0.0 ? fmax / sum.mean_contact_force : 0.0;
    sum.roundoff_floor = last.floor;
  }
  sum.unjammed = last.unjammed;

  std::ostringstream msg;
  switch (out) {
    case Outcome::kConverged:
      sum.termination = Termination::kConverged;
      if (sum.unjammed)
        msg << "unjammed: " << (sum.contacts == 0 ? "no contact left" : "energy per particle below threshold");
      else
        msg << "converged: residual " << sum.residual << " < " << options.force_tolerance;
      break;
    case Outcome::kFloor:
      sum.termination = Termination::kConverged;
      sum.roundoff_limited = true;
      msg << "converged to the round-off floor: residual " << sum.residual << " (tolerance "
          << options.force_tolerance << " unreachable; floor estimate " << last.floor << ")";
      break;
    case Outcome::kStalled:
    case Outcome::kUphill:
      if (options.accept_roundoff_floor && last.floor > 0.0 &&
          last.residual <= options.roundoff_factor * last.floor) {
        sum.termination = Termination::kConverged;
        sum.roundoff_limited = true;
        msg << "converged to the round-off floor: residual " << sum.residual << " (tolerance "
            << options.force_tolerance << " unreachable; floor estimate " << last.floor << ")";
      } else if (out == Outcome::kUphill) {
        sum.termination = Termination::kFailure;
        sum.stalled = true;
        msg << "FIRE: more than " << options.fire.max_uphill
            << " consecutive uphill steps (P <= 0) at residual " << sum.residual;
      } else {
        sum.termination = Termination::kFailure;
        sum.stalled = true;
        msg << "stalled at residual " << sum.residual << " (floor estimate " << last.floor
            << ", tolerance " << options.force_tolerance << ")";
      }
      break;
    case Outcome::kBudget:
      sum.termination = Termination::kEventBudget;
      msg << "iteration budget (" << options.max_iterations << ") reached at residual " << sum.residual;
      break;
    case Outcome::kWall:
      sum.termination = Termination::kWallBudget;
      msg << "wall budget reached at residual " << sum.residual;
      break;
    case Outcome::kUser:
      sum.termination = Termination::kUserStopped;
      msg << "stopped by the reporter at residual " << sum.residual;
      break;
    case Outcome::kNonFinite:
      sum.termination = Termination::kFailure;
      msg << "non-finite energy or forces (coincident particles?)";
      break;
  }
  if (!sum.nlopt_result.empty()) msg << "; last NLopt run: " << sum.nlopt_result;
  sum.message = msg.str();
  sum.wall_seconds = Seconds(t0);
  return sum;
}

}  // namespace jampack
