// FIRE 2.0, our L-BFGS and NLopt L-BFGS energy minimisation (see minimizer.h for units,
// criteria and our L-BFGS).
//
// NLopt L-BFGS notes (NLopt 2.7, Luksan's PLIS code behind nlopt::LD_LBFGS):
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

#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/core/limits.h"
#include "jampack/neighbor/verlet_list.h"
#include "jampack/soft/force_field.h"
#include "jampack/soft/minimization_cache.h"
#include "vector_ops.h"

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <sstream>

namespace jampack {

int RelaxedCellStrains(const MinimizerOptions& o) {
  return o.relax_cell == MinimizerOptions::CellRelax::kIsotropic ? 0 : kCellShapeStrains;
}

const char* MethodName(MinimizerOptions::Method m) {
  switch (m) {
    case MinimizerOptions::Method::kFire: return "FIRE";
    case MinimizerOptions::Method::kLbfgs: return "L-BFGS";
    case MinimizerOptions::Method::kNlopt: return "NLopt L-BFGS";
  }
  return "unknown";
}

bool MinimizerOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  const FireParameters& f = fire;
  if (method != Method::kFire && method != Method::kLbfgs && method != Method::kNlopt)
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
  else if (threads < 1 || threads > 256)
    s << "minimizer: threads must be in [1, 256] (got " << threads << ")";
  else if (!std::isfinite(target_pressure) || target_pressure < 0.0)
    s << "minimizer: target pressure must be finite and >= 0 Pa (got " << target_pressure << ")";
  else if (relax_cell == CellRelax::kAll && !(target_pressure > 0.0))
    s << "minimizer: relaxing all six cell strains needs a target pressure > 0 Pa";
  else if (relax_cell == CellRelax::kShape && target_pressure != 0.0)
    s << "minimizer: relaxing the cell shape at fixed volume takes no target pressure (got "
      << target_pressure << " Pa; use all six strains at a pressure)";
  else if (!std::isfinite(pressure_tolerance) || !(pressure_tolerance > 0.0 && pressure_tolerance < 1.0))
    s << "minimizer: pressure tolerance must be in (0, 1) (got " << pressure_tolerance << ")";
  else if (!(max_phi > 0.0 && max_phi <= limits::kMaxStatePhi))
    s << "minimizer: max phi must be in (0, " << limits::kMaxStatePhi << "] (got " << max_phi << ")";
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
  else if (!std::isfinite(lbfgs_max_step) || !(lbfgs_max_step > 0.0))
    s << "minimizer: L-BFGS max step must be finite and > 0 (got " << lbfgs_max_step << ")";
  else if (!std::isfinite(lbfgs_max_step_overlaps) || lbfgs_max_step_overlaps < 0.0)
    s << "minimizer: L-BFGS max step in overlaps must be finite and >= 0 (got " << lbfgs_max_step_overlaps << ")";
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

using vec::AddScaled;
using vec::Dot;
using vec::FireMix;
using vec::MaxAbs;
using vec::MaxNorm2;
using vec::ScaleTo;

constexpr double kEps = std::numeric_limits<double>::epsilon();

// The law in units of length l and force f0 (energy f0 l).
ContactLaw ReducedLaw(const ContactLaw& law, double l, double f0) {
  ContactLaw r = law;
  if (law.kind == ContactLaw::kHertz)
    r.material.shear_modulus = law.material.shear_modulus * l * l / f0;  // E* scales with G
  else
    r.epsilon = law.epsilon / (f0 * l);
  return r;
}


// One energy/force evaluation with the convergence figures (reduced units). The forces are in
// the caller's buffer.
struct Eval {
  double energy = 0.0;
  std::size_t contacts = 0;
  double mean_fn = 0.0, max_f = 0.0, k_max = 0.0, mean_overlap = 0.0;
  double residual = 0.0, floor = 0.0;
  double pressure_error = 0.0;  // |p / target - 1| (target pressure only)
  double elastic = 0.0;         // U (energy is U + p V with a target pressure)
  bool finite = true, unjammed = false, converged = false;
};

// The reduced system the minimisers work on: the lean force field, positions q (3n, SoA, the
// field's spatial order) in reduced units.
class System {
 public:
  System(const Packing& si, const ContactLaw& law, const MinimizerOptions& o) : opt_(o) {
    const std::size_t n = si.size();
    // Length unit: the power of two nearest the mean radius (exact scaling in and out).
    l_ = std::exp2(std::round(std::log2(si.MeanRadius())));
    Packing rp;
    rp.box = Box::FromMatrix(si.box.h() / l_);
    rp.radius.resize(n);
    rp.position.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      rp.radius[i] = si.radius[i] / l_;
      rp.position[i] = si.position[i] / l_;
    }
    f_native_ = law.kind == ContactLaw::kHertz ? EffectiveYoungModulus(law.material) * l_ * l_ : law.epsilon / l_;
    // Force unit from the mean contact stiffness of the input, and the input's energy (one
    // evaluation in native units).
    double kbar = 1.0;
    {
      SoftForceField probe(rp, ReducedLaw(law, l_, f_native_), o.verlet_skin);  // (one evaluation: serial)
      std::vector<double> q(3 * n), f(3 * n), d(n);
      probe.Gather(rp.position, q.data());
      ForceFieldResult r;
      probe.Evaluate(q.data(), f.data(), &r, d.data());
      double ksum = 0.0;
      for (double v : d) ksum += v;
      if (r.contacts > 0) kbar = 0.5 * ksum / static_cast<double>(r.contacts);
      initial_energy_ = r.energy * f_native_ * l_;
      if (!std::isfinite(kbar) || !(kbar > 0.0)) kbar = 1.0;
    }
    f0_ = f_native_ * kbar;
    rlaw_ = ReducedLaw(law, l_, f0_);
    std::string why;
    if (!rlaw_.IsValid(&why)) throw Error("minimizer: reduced contact law invalid (" + why + ")");
    field_ = std::make_unique<SoftForceField>(rp, rlaw_, o.verlet_skin, o.threads);
    baro_ = o.target_pressure > 0.0;
    shape_ = o.relax_cell == MinimizerOptions::CellRelax::kShape;
    cell_ = shape_ || (baro_ && o.relax_cell == MinimizerOptions::CellRelax::kAll);
    q_.assign(3 * n + (cell_ ? 6 : baro_ ? 1 : 0), 0.0);
    field_->Gather(rp.position, q_.data());
    box_scale_ = rp.box.Lengths().maxCoeff();
    L0_ = rp.box.Lengths();
    h0_ = rp.box.h();
    ortho0_ = rp.box.IsOrthorhombic();
    V0_ = ortho0_ ? L0_.prod() : rp.box.Volume();
    min_width_ = 2.0 * (2.0 * rp.MaxRadius() + o.verlet_skin);
    if (cell_ || baro_) {  // the cell variables' scale, and the deformed positions handed to the field
      u_scale_ = std::sqrt(static_cast<double>(n));
      x_.resize(3 * n);
    }
    if (baro_) {
      p_target_ = o.target_pressure * l_ * l_ / f0_;
      // The box may not shrink below the neighbour search's minimum (twice the search radius)
      // nor beyond a packing fraction of max_phi: a box variable there is treated
      // as infeasible (non-finite), so the line search steps back and an impossible target
      // ends as a failure, not an exception.
      const double lmin_cut = min_width_ / rp.box.PerpendicularWidths().minCoeff();
      const double lmin_phi = std::cbrt(rp.PackingFraction() / o.max_phi);
      lambda_min_ = std::max(lmin_cut, lmin_phi);
    }
  }

  std::size_t size() const { return field_->size(); }
  // 3n positions, and with a target pressure the box variable u = sqrt(n) ln(L / L_input) last,
  // or with relax_cell kAll six cell variables (CellMatrix).
  std::size_t dim() const { return q_.size(); }
  bool cell_varies() const { return baro_ || cell_; }
  // Box scale L / L_input at q (1 without a target pressure).
  double BoxScale(const double* q) const {
    if (cell_) return std::cbrt(CellMatrix(q).determinant());
    return baro_ ? std::exp(q[3 * size()] / u_scale_) : 1.0;
  }
  // relax_cell kAll: the deformation F (upper triangular) of the input cell, h = F h_input, x = F q:
  // F_aa = exp(u_a / sqrt n) (u_0..u_2 = xx, yy, zz), F_12 = u_3 / sqrt n (yz), F_02 = u_4 / sqrt n
  // (xz), F_01 = u_5 / sqrt n (xy), u = q[3n..3n+5]. kShape (volume fixed): F_22 =
  // exp(-(u_0 + u_1) / sqrt n) instead, and u_2 unused (its force is zero, so it never moves).
  Mat3 CellMatrix(const double* q) const {
    const double* u = q + 3 * size();
    Mat3 F = Mat3::Zero();
    for (int a = 0; a < 3; ++a) F(a, a) = std::exp(u[a] / u_scale_);
    if (shape_) F(2, 2) = std::exp(-(u[0] + u[1]) / u_scale_);
    F(1, 2) = u[3] / u_scale_;
    F(0, 2) = u[4] / u_scale_;
    F(0, 1) = u[5] / u_scale_;
    return F;
  }
  // The largest displacement of a grain in a step d (reduced length), counting a box step as
  // the change of a contact distance it causes (2 radii times the strain).
  double MaxStep(const double* d) const {
    const std::size_t n = size();
    double m = std::sqrt(MaxNorm2(d, d + n, d + 2 * n, n));
    if (cell_) {
      for (int a = 0; a < 6; ++a) m = std::max(m, 2.0 * std::fabs(d[3 * n + a]) / u_scale_);
    } else if (baro_) {
      m = std::max(m, 2.0 * std::fabs(d[3 * n]) / u_scale_);
    }
    return m;
  }
  double* q() { return q_.data(); }
  double length_unit() const { return l_; }
  double force_unit() const { return f0_; }
  double initial_energy() const { return initial_energy_; }  // [J], at the input positions
  std::int64_t builds() const { return field_->builds(); }
  // Positions back into the caller's order and SI.
  void Export(std::vector<Vec3>* x) const {
    field_->Scatter(q_.data(), x);
    if (cell_) {
      const Mat3 F = CellMatrix(q_.data()) * l_;
      for (Vec3& v : *x) v = F * v;
      return;
    }
    const double s = l_ * BoxScale(q_.data());
    for (Vec3& v : *x) v *= s;
  }
  // The box at the current q in SI (the input box unless there is a target pressure).
  Box ExportBox() const {
    if (cell_) return Box::FromMatrix(CellMatrix(q_.data()) * h0_ * l_);
    if (!ortho0_) return Box::FromMatrix(h0_ * (l_ * BoxScale(q_.data())));
    const Vec3 L = L0_ * (l_ * BoxScale(q_.data()));
    return Box::Orthorhombic(L[0], L[1], L[2]);
  }

  // Energy and forces at q into f (3n), and the convergence figures; diag (n) if given.
  // With a target pressure: f holds -dH/dq (H = U + p V), i.e. the forces times the box scale
  // for the positions and (tr W - 3 p V) / u_scale for the box variable, and e->energy is H.
  void Evaluate(const double* qv, double* f, Eval* e, double* diag = nullptr) {
    const std::size_t n = size();
    const double* q = qv;
    double lambda = 1.0;
    Mat3 F = Mat3::Identity();
    if (cell_) {
      F = CellMatrix(qv);
      const Box cell = Box::FromMatrix(F * h0_);
      if (!F.allFinite() || (baro_ && !(F.determinant() > lambda_min_ * lambda_min_ * lambda_min_)) ||
          !(cell.PerpendicularWidths().minCoeff() > min_width_)) {
        e->finite = false;
        e->converged = false;
        return;
      }
      const double *qx = qv, *qy = qv + n, *qz = qv + 2 * n;
      for (std::size_t k = 0; k < n; ++k) {
        x_[k] = F(0, 0) * qx[k] + F(0, 1) * qy[k] + F(0, 2) * qz[k];
        x_[n + k] = F(1, 1) * qy[k] + F(1, 2) * qz[k];
        x_[2 * n + k] = F(2, 2) * qz[k];
      }
      field_->SetBox(cell.h());
      q = x_.data();
    } else if (baro_) {
      lambda = BoxScale(qv);
      if (!std::isfinite(lambda) || !(lambda > lambda_min_)) {
        e->finite = false;
        e->converged = false;
        return;
      }
      ScaleTo(x_.data(), lambda, qv, 3 * n);
      if (ortho0_) field_->SetBoxLengths(L0_ * lambda);
      else field_->SetBox(h0_ * lambda);
      q = x_.data();
    }
    field_->Update(q);
    ForceFieldResult r;
    field_->Evaluate(q, f, &r, diag);
    e->energy = r.energy;
    e->elastic = r.energy;
    e->contacts = r.contacts;
    bool finite = std::isfinite(r.energy);
    const double fmax2 = MaxNorm2(f, f + n, f + 2 * n, n);
    if (!std::isfinite(fmax2)) finite = false;
    const double xmax = MaxAbs(q, 3 * n, box_scale_);
    e->finite = finite;
    e->max_f = std::sqrt(fmax2);
    e->k_max = r.max_stiffness;
    e->mean_fn = r.contacts > 0 ? r.sum_normal_force / static_cast<double>(r.contacts) : 0.0;
    e->mean_overlap = r.contacts > 0 ? r.sum_overlap / static_cast<double>(r.contacts) : 0.0;
    if (e->contacts > 0 && e->mean_fn > 0.0 && std::isfinite(e->mean_fn)) {
      e->residual = e->max_f / e->mean_fn;
      e->floor = kEps * xmax * e->k_max / e->mean_fn;
    } else {
      e->residual = 0.0;
      e->floor = 0.0;
    }
    const double native_energy_per_particle =
        r.energy * (f0_ / f_native_) / static_cast<double>(std::max<std::size_t>(1, n));
    e->unjammed = finite && (e->contacts == 0 || native_energy_per_particle < opt_.unjammed_energy);
    e->converged = finite && (e->unjammed || e->residual < opt_.force_tolerance);
    if (cell_) {
      // -dH/dq = F^T f; -dH/dF = (W - p V I) F^-T, restricted to the six upper entries and
      // times dF/du (F_aa / sqrt n on the diagonal, 1 / sqrt n off it; kShape: p = 0, V fixed,
      // and F_22 moves with u_0 and u_1).
      const double V = shape_ ? V0_ : V0_ * F.determinant();
      const Mat3 W = r.Virial();
      Mat3 G = W;
      for (int a = 0; a < 3; ++a) G(a, a) -= p_target_ * V;
      G = G * F.inverse().transpose();
      double *gx = f, *gy = f + n, *gz = f + 2 * n;
      for (std::size_t k = 0; k < n; ++k) {
        const double a = gx[k], b = gy[k], c = gz[k];
        gx[k] = F(0, 0) * a;
        gy[k] = F(0, 1) * a + F(1, 1) * b;
        gz[k] = F(0, 2) * a + F(1, 2) * b + F(2, 2) * c;
      }
      double* fu = f + 3 * n;
      for (int a = 0; a < 3; ++a) fu[a] = G(a, a) * F(a, a) / u_scale_;
      if (shape_) {
        fu[0] -= G(2, 2) * F(2, 2) / u_scale_;
        fu[1] -= G(2, 2) * F(2, 2) / u_scale_;
        fu[2] = 0.0;
      }
      fu[3] = G(1, 2) / u_scale_;
      fu[4] = G(0, 2) / u_scale_;
      fu[5] = G(0, 1) / u_scale_;
      // The stress error: every component of W / V - p I against p (kShape: p = tr W / 3V,
      // the deviatoric stress against the pressure).
      const double pref = shape_ ? W.trace() / (3.0 * V) : p_target_;
      double err = 0.0;
      for (int a = 0; a < 3; ++a)
        for (int b = a; b < 3; ++b) err = std::max(err, std::fabs(W(a, b) / V - (a == b ? pref : 0.0)));
      e->pressure_error = pref > 0.0 ? err / pref : 0.0;
      e->energy = r.energy + p_target_ * V;
      bool fin = finite;
      for (int a = 0; a < 6; ++a) fin = fin && std::isfinite(fu[a]);
      e->finite = fin;
      if (!shape_) e->unjammed = false;  // (at fixed volume the packing may unjam, as at fixed cell)
      e->residual = std::max(e->residual, e->pressure_error * opt_.force_tolerance / opt_.pressure_tolerance);
      e->converged = e->finite && (e->unjammed || (e->residual < opt_.force_tolerance &&
                                                   e->pressure_error < opt_.pressure_tolerance));
    } else if (baro_) {
      const double V = V0_ * lambda * lambda * lambda;
      const double trw = r.virial[0] + r.virial[1] + r.virial[2];
      e->pressure_error = std::fabs(trw / (3.0 * V * p_target_) - 1.0);
      e->energy = r.energy + p_target_ * V;
      ScaleTo(f, lambda, f, 3 * n);
      f[3 * n] = (trw - 3.0 * p_target_ * V) / u_scale_;
      e->finite = finite && std::isfinite(f[3 * n]);
      e->unjammed = false;
      // One figure of merit for the stall clock and the floor: the force residual, or the
      // pressure error in the same units (pressure_tolerance <-> force_tolerance), whichever
      // is further from convergence.
      e->residual = std::max(e->residual, e->pressure_error * opt_.force_tolerance / opt_.pressure_tolerance);
      e->converged = e->finite && e->residual < opt_.force_tolerance && e->pressure_error < opt_.pressure_tolerance;
    }
    if (opt_.accept_roundoff_floor && e->finite && e->floor > 0.0 && e->residual <= opt_.roundoff_factor * e->floor &&
        e->residual < band_residual_) {
      band_residual_ = e->residual;
      band_q_.assign(qv, qv + dim());
    }
  }

  // The floor rule (StallClock::Floor) stops a run whose best residual lay in the round-off band
  // (roundoff_factor floors) for floor_patience iterations, though the current point may have
  // wandered out of it again (N = 10^4 at 4 Pa: 150 floors, where the verdict's balance test
  // allows 100). Evaluate keeps the point of lowest residual inside the band; this puts it back
  // as the iterate when `current` lies outside the band (true), and does nothing otherwise.
  bool RestoreBestInBand(const Eval& current) {
    if (band_q_.empty() || !(current.residual > opt_.roundoff_factor * current.floor)) return false;
    q_ = band_q_;
    return true;
  }

 private:
  double band_residual_ = std::numeric_limits<double>::infinity();
  std::vector<double> band_q_;  // the point of band_residual_ (empty: none in the band yet)
  const MinimizerOptions& opt_;
  ContactLaw rlaw_;
  std::unique_ptr<SoftForceField> field_;
  std::vector<double> q_;
  double l_ = 1.0, f0_ = 1.0, f_native_ = 1.0, box_scale_ = 1.0, initial_energy_ = 0.0;
  // Target pressure (barostat): reduced target, the box variable's scale, input box, and the
  // scaled positions handed to the field.
  bool baro_ = false, cell_ = false, shape_ = false, ortho0_ = true;
  double p_target_ = 0.0, u_scale_ = 1.0, V0_ = 1.0, lambda_min_ = 0.0, min_width_ = 0.0;
  Mat3 h0_ = Mat3::Identity();  // the input cell (reduced units)
  Vec3 L0_ = Vec3::Ones();
  std::vector<double> x_;
};

// Stall and round-off floor detection. A 10 % improvement of the best residual resets the
// clock (or an energy drop of 1e-4 of itself, see Observe). Floor(): the residual is within twice the floor
// estimate (the rounding of ~sqrt(z) contact forces per grain, maximised over grains, easily
// reaches that), or has stayed within the floor band for `floor_patience` iterations (only with
// accept_roundoff_floor). Stalled(): no gain for stall_iterations.
struct StallClock {
  const MinimizerOptions* opt = nullptr;
  double mark = std::numeric_limits<double>::infinity();
  double mark_energy = std::numeric_limits<double>::infinity();
  std::int64_t mark_iteration = 0;
  // Progress is a 10 % drop of the residual, or a drop of the energy by kEnergyProgress of
  // itself. The latter is how an unjamming packing progresses (forces and <F_n> vanish together
  // while the energy decays to 0), and how a large packing rearranges from a hypostatic
  // hard-sphere start: measured at N = 10^4, the residual wanders between 1e-2 and 1e-1 for
  // ~3*10^4 evaluations while the energy falls steadily by ~0.1 % per 10^3, then the packing
  // settles and converges in a few 10^3 more. Round-off moves the energy by ~1e-13 of itself,
  // far below the threshold, so a run crawling at its floor still stalls.
  // (With a target pressure the energy is the enthalpy U + p V, and the drop is measured
  // against the elastic part U: p V is ~10^4 U near jamming.)
  static constexpr double kEnergyProgress = 1e-4;
  double mark_scale = std::numeric_limits<double>::infinity();
  void Observe(const Eval& e, std::int64_t it) {
    if (e.residual < 0.9 * mark || e.energy < mark_energy - kEnergyProgress * mark_scale) {
      mark = std::min(mark, e.residual);
      if (e.energy < mark_energy) {
        mark_energy = e.energy;
        mark_scale = std::fabs(e.elastic);
      }
      mark_iteration = it;
    }
  }
  bool Floor(const Eval& e, std::int64_t it) const {
    if (!opt->accept_roundoff_floor || !(e.floor > 0.0)) return false;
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

// The checks every method makes after an evaluation (iteration `it`); true to stop with *out.
bool CheckStop(const Eval& e, std::int64_t it, const MinimizerOptions& o, StallClock& stall, Reporter* reporter,
               const char* method, Clock::time_point t0, Outcome* out) {
  if (!e.finite) return *out = Outcome::kNonFinite, true;
  if (e.converged) return *out = Outcome::kConverged, true;
  stall.Observe(e, it);
  if (stall.Floor(e, it)) return *out = Outcome::kFloor, true;
  if (stall.Stalled(it)) return *out = Outcome::kStalled, true;
  if (it >= o.max_iterations) return *out = Outcome::kBudget, true;
  if (it % o.report_every == 0) {
    if (o.max_wall_seconds > 0.0 && Since(t0) > o.max_wall_seconds) return *out = Outcome::kWall, true;
    if (!Report(reporter, method, it, e)) return *out = Outcome::kUser, true;
  }
  return false;
}

// ------------------------------------------------------------------------------------ FIRE
Outcome RunFire(System& sys, const MinimizerOptions& o, Reporter* reporter, Clock::time_point t0,
                MinimizerSummary* sum, Eval* last) {
  const FireParameters& fp = o.fire;
  double* x = sys.q();
  const std::size_t m = sys.dim();
  std::vector<double> F(m), v(m, 0.0), dx(m, 0.0);
  std::vector<double> best_x(x, x + m);
  double best_residual = std::numeric_limits<double>::infinity();
  Eval e;
  sys.Evaluate(x, F.data(), &e);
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
    const double P = Dot(F.data(), v.data(), m);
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
        for (std::size_t k = 0; k < m; ++k) x[k] -= 0.5 * dx[k];
      std::fill(v.begin(), v.end(), 0.0);
    }
    // Semi-implicit Euler with FIRE mixing (unit masses): v += dt F; v = (1-a) v + a |v| F/|F|.
    AddScaled(v.data(), v.data(), dt, F.data(), m);
    const double v2 = Dot(v.data(), v.data(), m), f2 = Dot(F.data(), F.data(), m);
    const double mix = f2 > 0.0 ? alpha * std::sqrt(v2 / f2) : 0.0;
    FireMix(v.data(), dx.data(), F.data(), 1.0 - alpha, mix, dt, m);
    const double dmax = sys.MaxStep(dx.data());
    if (dmax > fp.max_displacement) {
      const double s = fp.max_displacement / dmax;
      ScaleTo(dx.data(), s, dx.data(), m);
    }
    AddScaled(x, x, 1.0, dx.data(), m);  // 1.0 * dx is dx: x += dx

    sys.Evaluate(x, F.data(), &e);
    ++sum->evaluations;
    if (e.finite && !e.converged && e.residual < best_residual) {
      best_residual = e.residual;
      std::copy(x, x + m, best_x.begin());
      *last = e;
    }
    if (CheckStop(e, it, o, stall, reporter, "FIRE", t0, &out)) break;
  }
  sum->iterations = std::min(it, o.max_iterations);
  if (out == Outcome::kConverged) {
    *last = e;
  } else if (best_residual < std::numeric_limits<double>::infinity()) {
    std::copy(best_x.begin(), best_x.end(), x);  // the best point seen (its evaluation is in *last)
  } else {
    *last = e;
  }
  return out;
}

// ------------------------------------------------------------------------------ our L-BFGS
Outcome RunOwnLbfgs(System& sys, const MinimizerOptions& o, Reporter* reporter, Clock::time_point t0,
                    MinimizerSummary* sum, Eval* last) {
  double* x = sys.q();
  const std::size_t n = sys.size(), m = sys.dim();
  const int mem = o.lbfgs_memory;
  std::int64_t rejected = 0;  // line-search trials refused
  std::vector<double> F(m), Fn(m), xn(m), d(m), diag(n), invp(n + 1);
  std::vector<double> S(std::size_t(mem) * m), Y(std::size_t(mem) * m), rho(mem), a(mem);
  int stored = 0, newest = -1;
  Eval e, en;
  sys.Evaluate(x, F.data(), &e, diag.data());
  ++sum->evaluations;
  *last = e;
  if (!e.finite) return Outcome::kNonFinite;
  if (e.converged) return Outcome::kConverged;
  StallClock stall;
  stall.opt = &o;
  stall.Observe(e, 0);
  if (stall.Floor(e, 0)) return Outcome::kFloor;

  // Preconditioner P (per grain, the same for x, y, z): the summed contact stiffness at the
  // current point, refreshed after every accepted step (it is a by-product of the evaluation),
  // floored at 1e-3 of the mean over grains in contact; the identity scaled by that mean when off.
  // The box variable (target pressure) gets the mean.
  auto set_preconditioner = [&]() {
    double s = 0.0;
    std::size_t c = 0;
    for (double v : diag)
      if (v > 0.0) s += v, ++c;
    const double mean = c > 0 ? s / static_cast<double>(c) : 1.0;
    if (o.lbfgs_precondition)
      for (std::size_t k = 0; k < n; ++k) invp[k] = 1.0 / std::max(diag[k], 1e-3 * mean);
    else
      std::fill(invp.begin(), invp.end() - 1, 1.0 / mean);
    invp[n] = 1.0 / mean;
  };
  set_preconditioner();
  auto apply_invp = [&](double* v, double scale) {
    if (!o.lbfgs_precondition) {  // P = mean I
      ScaleTo(v, scale * invp[n], v, m);
      return;
    }
    for (int c = 0; c < 3; ++c)
      for (std::size_t k = 0; k < n; ++k) v[c * n + k] *= scale * invp[k];
    for (std::size_t k = 3 * n; k < m; ++k) v[k] *= scale * invp[n];
  };

  const double c1 = 1e-4;
  double newest_yhy = 0.0;         // y.P^-1.y of the newest pair under the current P ...
  bool newest_yhy_valid = false;   // ... when the pair was stored after P was last set
  double cap_factor = o.lbfgs_max_step_overlaps;
  std::int64_t grown_at = 0;
  int failures = 0;
  Outcome out = Outcome::kBudget;
  std::int64_t it = 0;
  bool stop = false;
  while (!stop) {
    // Direction d = H F (two-loop recursion; y = g_new - g_old = F_old - F_new).
    std::copy(F.begin(), F.end(), d.begin());
    vec::TwoLoop(
        d.data(), m, stored, newest, mem, rho.data(), a.data(), [&](int i) { return &S[std::size_t(i) * m]; },
        [&](int i) { return &Y[std::size_t(i) * m]; },
        [&](double* dd) {
          double gamma = 1.0;
          if (stored > 0) {
            double yhy = newest_yhy;  // computed with the pair under the same P (below)
            if (!newest_yhy_valid) {
              const double* yi = &Y[std::size_t(newest) * m];
              yhy = 0.0;
              for (int c = 0; c < 3; ++c)
                for (std::size_t k = 0; k < n; ++k) yhy += yi[c * n + k] * yi[c * n + k] * invp[k];
              for (std::size_t k = 3 * n; k < m; ++k) yhy += yi[k] * yi[k] * invp[n];
            }
            if (yhy > 0.0) gamma = 1.0 / (rho[newest] * yhy);  // s.y / y.P^-1.y
          }
          apply_invp(dd, gamma);
        });
    newest_yhy_valid = false;
    double g0 = -Dot(F.data(), d.data(), m);
    if (!(g0 < 0.0)) {  // not a descent direction: forget the memory, preconditioned steepest descent
      stored = 0;
      ++sum->restarts;
      std::copy(F.begin(), F.end(), d.begin());
      apply_invp(d.data(), 1.0);
      g0 = -Dot(F.data(), d.data(), m);
      if (!(g0 < 0.0)) {  // F = 0 exactly (or NaN): nothing to do
        out = Outcome::kStalled;
        break;
      }
    }
    const double dmax = sys.MaxStep(d.data());
    // Step cap: lbfgs_max_step, and lbfgs_max_step_overlaps mean contact overlaps (the size of
    // the basin a jammed packing sits in: a longer step along a soft direction can leave it).
    // The overlap cap doubles (up to 64x) after every 1000 evaluations without progress (a
    // packing that must rearrange, or unjam, moves further than its overlaps) and returns to
    // its base value with progress.
    if (stall.mark_iteration > grown_at) {
      cap_factor = o.lbfgs_max_step_overlaps;
      grown_at = stall.mark_iteration;
    } else if (it - grown_at > 1000 && cap_factor < 64.0 * o.lbfgs_max_step_overlaps) {
      cap_factor *= 2.0;
      grown_at = it;
    }
    double cap = o.lbfgs_max_step;
    if (cap_factor > 0.0 && e.mean_overlap > 0.0) cap = std::min(cap, cap_factor * e.mean_overlap);
    double alpha = std::min(1.0, cap / dmax);
    bool accepted = false;
    for (int trial = 0; trial < 30; ++trial) {
      AddScaled(xn.data(), x, alpha, d.data(), m);
      sys.Evaluate(xn.data(), Fn.data(), &en, diag.data());
      ++sum->evaluations;
      ++it;
      const double g1 = -Dot(Fn.data(), d.data(), m);
      if (en.converged) {  // done, whatever the line search would say
        std::copy(xn.begin(), xn.end(), x);
        std::swap(F, Fn);
        e = en;
        accepted = true;
        break;
      }
      if (en.finite && std::isfinite(g1) && 0.5 * (g0 + g1) <= c1 * g0) {
        accepted = true;
        break;
      }
      if (CheckStop(en, it, o, stall, reporter, "L-BFGS", t0, &out) && out != Outcome::kNonFinite) {
        stop = true;
        break;
      }
      ++rejected;
      // Shrink: the secant zero of g along d, within [0.1, 0.5] of the trial.
      double f = (en.finite && std::isfinite(g1) && g1 > g0) ? -g0 / (g1 - g0) : 0.1;
      alpha *= std::clamp(f, 0.1, 0.5);
    }
    if (stop) break;
    if (e.converged) {
      out = Outcome::kConverged;
      break;
    }
    if (!accepted) {  // line search failed: reset the memory and try again from here
      ++sum->restarts;
      stored = 0;
      if (++failures > o.lbfgs_max_restarts) {
        out = Outcome::kStalled;
        break;
      }
      continue;
    }
    failures = 0;
    // The preconditioner of the accepted point (from its evaluation, the last into diag), then the pair (s, y) =
    // (alpha d, F - Fn), stored when s.y > 0. The same pass sums the next direction's scaling
    // y.P^-1.y in the order the middle step would (element by element: the same bits); the two
    // sums are single chains, latency-bound, and run side by side here.
    set_preconditioner();
    {
      const int slot = (newest + 1) % mem;
      double* si = &S[std::size_t(slot) * m];
      double* yi = &Y[std::size_t(slot) * m];
      double sy = 0.0, yhy = 0.0;
      for (int c = 0; c < 3; ++c)
        for (std::size_t k = 0; k < n; ++k) {
          const std::size_t K = c * n + k;
          si[K] = xn[K] - x[K];
          yi[K] = F[K] - Fn[K];
          sy += si[K] * yi[K];
          yhy += yi[K] * yi[K] * invp[k];
        }
      for (std::size_t K = 3 * n; K < m; ++K) {
        si[K] = xn[K] - x[K];
        yi[K] = F[K] - Fn[K];
        sy += si[K] * yi[K];
        yhy += yi[K] * yi[K] * invp[n];
      }
      if (sy > 0.0 && std::isfinite(sy)) {
        rho[slot] = 1.0 / sy;
        newest = slot;
        stored = std::min(stored + 1, mem);
        newest_yhy = yhy;
        newest_yhy_valid = true;
      }
    }
    std::copy(xn.begin(), xn.end(), x);
    std::swap(F, Fn);
    e = en;
    *last = e;
    if (CheckStop(e, it, o, stall, reporter, "L-BFGS", t0, &out)) break;
  }
  sum->iterations = it;
  *last = e;
  sum->rejected_steps = rejected;
  return out;
}
// ---------------------------------------------------------------------------- NLopt L-BFGS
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
  std::vector<double> prev_x, prev_f, f;
  double prev_value = 0.0;
  // Best point seen (lowest objective within the current run; across runs by residual).
  double best_value = std::numeric_limits<double>::infinity();
  std::vector<double> best_x;
  Eval best_eval;
  bool have_best = false;
  // Global best by residual (what we return on a stall).
  double global_best_residual = std::numeric_limits<double>::infinity();
  std::vector<double> global_best_x;
  Eval global_best_eval;
  StallClock stall;
  bool stop = false;
  Outcome outcome = Outcome::kBudget;
  std::vector<double> converged_x;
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
    double* xp = sys.q();
    const std::size_t m = sys.dim();
    for (std::size_t k = 0; k < m; ++k) xp[k] = y[k] / c.G;
    const std::vector<double> x(xp, xp + m);
    c.f.resize(m);
    Eval e;
    sys.Evaluate(xp, c.f.data(), &e);
    ++c.sum->evaluations;
    const std::int64_t it = c.sum->evaluations;
    if (!e.finite) return bail();
    const double G2 = c.G * c.G;
    double value;
    if (c.surrogate) {
      double w = 0.0;  // work of the forces from the previous evaluation, trapezoid rule
      if (c.have_prev)
        for (std::size_t k = 0; k < m; ++k) w += 0.5 * (c.f[k] + c.prev_f[k]) * (x[k] - c.prev_x[k]);
      value = (c.have_prev ? c.prev_value : 0.0) - G2 * w;
      c.prev_x = x;
      c.prev_f = c.f;
      c.prev_value = value;
      c.have_prev = true;
    } else {
      value = G2 * e.energy;
    }
    if (grad)
      for (std::size_t k = 0; k < m; ++k) grad[k] = -c.G * c.f[k];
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
      if (c.opt->max_wall_seconds > 0.0 && Since(c.t0) > c.opt->max_wall_seconds)
        request_stop(Outcome::kWall);
      else if (!Report(c.reporter, "NLopt L-BFGS", it, e))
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
  const double* x = sys.q();
  const std::size_t m = sys.dim();
  const unsigned n = static_cast<unsigned>(m);
  // Scale from the current forces.
  Eval e;
  c.f.resize(m);
  sys.Evaluate(x, c.f.data(), &e);
  ++c.sum->evaluations;
  const double fbar = e.mean_fn > 0.0 ? e.mean_fn : std::max(e.max_f, 1e-300);
  c.G = 1e-5 / (c.opt->force_tolerance * fbar);
  if (!std::isfinite(c.G) || !(c.G > 0.0)) c.G = 1.0;
  c.have_prev = false;
  c.best_value = std::numeric_limits<double>::infinity();
  c.have_best = false;

  std::vector<double> y(n);
  for (std::size_t k = 0; k < m; ++k) y[k] = c.G * x[k];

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
      nl.set_maxtime(std::max(1e-3, c.opt->max_wall_seconds - Since(c.t0)));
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

Outcome RunNloptLbfgs(System& sys, const MinimizerOptions& o, Reporter* reporter, Clock::time_point t0,
                 MinimizerSummary* sum, Eval* last) {
  LbfgsContext c;
  c.sys = &sys;
  c.opt = &o;
  c.reporter = reporter;
  c.t0 = t0;
  c.sum = sum;
  double* xp = sys.q();
  const std::size_t m = sys.dim();
  {
    Eval e;
    c.f.resize(m);
    sys.Evaluate(xp, c.f.data(), &e);
    ++sum->evaluations;
    *last = e;
    if (!e.finite) return Outcome::kNonFinite;
    if (e.converged) return Outcome::kConverged;
    c.global_best_residual = e.residual;
    c.global_best_x.assign(xp, xp + m);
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
    if (c.have_best) std::copy(c.best_x.begin(), c.best_x.end(), xp);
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
    std::copy(c.converged_x.begin(), c.converged_x.end(), xp);
    *last = c.converged_eval;
  } else {
    std::copy(c.global_best_x.begin(), c.global_best_x.end(), xp);
    *last = c.global_best_eval;
  }
  return out;
}

}  // namespace

namespace {
MinimizerSummary MinimizeNow(const MinimizerOptions& options, const ContactLaw& law, Packing& packing,
                             Reporter* reporter) {
  const Clock::time_point t0 = Clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (!law.IsValid(&why)) throw Error("minimizer: " + why);
  if (!packing.IsValid(&why)) throw Error("minimizer: " + why);
  if (packing.size() == 0) throw Error("minimizer: the packing has no particles");
  if (!packing.box.IsUpperTriangular())
    throw Error("minimizer: the cell matrix must be upper triangular (LAMMPS's triclinic convention)");

  MinimizerSummary sum;
  sum.method = options.method;
  System sys(packing, law, options);  // throws if the box is too small for the neighbour list
  sum.initial_energy = sys.initial_energy();
  Eval last;  // set by every method
  Outcome out = Outcome::kBudget;
  switch (options.method) {
    case MinimizerOptions::Method::kFire: out = RunFire(sys, options, reporter, t0, &sum, &last); break;
    case MinimizerOptions::Method::kLbfgs: out = RunOwnLbfgs(sys, options, reporter, t0, &sum, &last); break;
    case MinimizerOptions::Method::kNlopt: out = RunNloptLbfgs(sys, options, reporter, t0, &sum, &last); break;
  }

  if (out == Outcome::kFloor && sys.RestoreBestInBand(last)) {
    std::vector<double> f(sys.dim());
    sys.Evaluate(sys.q(), f.data(), &last);
  }

  // Back to SI (exact: the length unit is a power of two).
  sys.Export(&packing.position);
  if (sys.cell_varies()) {
    packing.box = sys.ExportBox();
    sum.box_scale = sys.BoxScale(sys.q());
  }
  sum.neighbor_builds = sys.builds();

  // Figures at the returned positions, in SI (the reference loop of energy.h).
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
      sum.termination = Termination::kIterationBudget;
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
  sum.wall_seconds = Since(t0);
  return sum;
}
}  // namespace

MinimizerSummary Minimize(const MinimizerOptions& options, const ContactLaw& law, Packing& packing,
                          Reporter* reporter) {
  if (!options.cache) return MinimizeNow(options, law, packing, reporter);
  // (Only a valid input was ever stored, and the key covers all of it: bad input misses and
  // fails in MinimizeNow as it would without a cache.)
  const std::uint64_t key = MinimizationKey(options, law, packing);
  Packing hit = packing;
  MinimizerSummary sum;
  if (options.cache->Lookup(key, hit, sum)) {
    packing = std::move(hit);
    return sum;
  }
  sum = MinimizeNow(options, law, packing, reporter);
  if (sum.termination != Termination::kUserStopped) options.cache->Store(key, packing, sum);
  return sum;
}

}  // namespace jampack
