// The frictional quasi-static stage (include/jampack/soft/frictional.h has the scheme).
#include "jampack/soft/frictional.h"

#include "jampack/contact/kernels.h"
#include "jampack/contact/material.h"
#include "jampack/contact/mindlin.h"
#include "jampack/core/error.h"
#include "jampack/neighbor/verlet_list.h"
#include "vector_ops.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <cstdio>
#include <sstream>
#include <unordered_map>

namespace jampack {
namespace {

constexpr double kSlidingFraction = 1.0 - 1e-9;

std::uint64_t Key(std::size_t i, std::size_t j, std::size_t n) { return std::uint64_t(i) * n + j; }

// The committed history of a state: spring (force on the lower index) per pair i < j.
std::unordered_map<std::uint64_t, Vec3> ReadHistory(const State& st) {
  const std::size_t n = st.packing.size();
  std::unordered_map<std::uint64_t, Vec3> hist;
  hist.reserve(st.contacts.size() * 2 + 1);
  for (std::size_t k = 0; k < st.contacts.size(); ++k) {
    const Contact& c = st.contacts[k];
    if (c.i < 0 || c.j < 0 || std::size_t(c.i) >= n || std::size_t(c.j) >= n || c.i == c.j) {
      std::ostringstream s;
      s << "contact history: entry " << k << " names particles (" << c.i << ", " << c.j << ") of a packing of " << n
        << " grains";
      throw Error(s.str());
    }
    std::size_t i = std::size_t(c.i), j = std::size_t(c.j);
    Vec3 h = c.tangential;
    if (i > j) {
      std::swap(i, j);
      h = -h;
    }
    hist[Key(i, j, n)] = h;
  }
  return hist;
}

// One increment's evaluator: grains at committed positions X (cell h0) carried by F to the cell
// h1 = F h0, then displaced by u; rotation increments theta.
class Increment {
 public:
  Increment(const FrictionalOptions& o, const State& st, const Mat3& F)
      : n_(st.packing.size()), mu_(o.material.friction), material_(o.material) {
    const Packing& pk = st.packing;
    h0_ = pk.box.h();
    h1_ = F * h0_;
    dh_ = h1_ - h0_;
    current_.box = Box::FromMatrix(h1_);
    current_.radius = pk.radius;
    current_.position.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) current_.position[i] = F * pk.position[i];
    base0_ = pk.position;
    theta_.assign(n_, Vec3::Zero());
    e_star_ = EffectiveYoungModulus(o.material);
    kt_pre_ = 8.0 * EffectiveShearModulus(o.material);
    l_ = pk.MeanRadius();
    hist_ = ReadHistory(st);
    list_ = VerletList(o.verlet_skin * l_);
    force_.assign(n_, Vec3::Zero());
    torque_.assign(n_, Vec3::Zero());
    // Every stored spring must belong to a touching pair of the committed state.
    for (const auto& [key, h] : hist_) {
      const std::size_t i = std::size_t(key / n_), j = std::size_t(key % n_);
      const Vec3 d = pk.box.MinimumImage(pk.position[i] - pk.position[j]);
      const double gap = d.norm() - (pk.radius[i] + pk.radius[j]);
      if (gap > 1e-9 * (pk.radius[i] + pk.radius[j])) {
        std::ostringstream s;
        s << "contact history: particles " << i << " and " << j << " have a stored contact but do not touch (gap "
          << gap << " m)";
        throw Error(s.str());
      }
    }
  }

  std::size_t size() const { return n_; }
  std::vector<Vec3>& position() { return current_.position; }
  std::vector<Vec3>& theta() { return theta_; }
  const std::vector<Vec3>& force() const { return force_; }
  const std::vector<Vec3>& torque() const { return torque_; }
  double mean_normal_force() const { return mean_fn_; }
  double mean_stiffness() const { return mean_kn_; }
  std::size_t contacts() const { return n_contacts_; }
  double max_overlap() const { return max_overlap_; }  // max delta / ((R_i + R_j) / 2)

  // Forces and torques at the current displacement; with `commit` also the new history and the report.
  void Evaluate(std::vector<Contact>* out = nullptr, FrictionalReport* rep = nullptr, double* dissipated = nullptr,
                std::vector<FrictionalContact>* detail = nullptr) {
    if (list_.Update(current_)) Rebuild();
    std::fill(force_.begin(), force_.end(), Vec3::Zero());
    std::fill(torque_.begin(), torque_.end(), Vec3::Zero());
    const std::vector<double>& R = current_.radius;
    const std::vector<Vec3>& x = current_.position;
    double sum_fn = 0.0, sum_kn = 0.0, max_ov = 0.0;
    std::size_t nc = 0;
    std::vector<int> count;
    if (rep) {
      *rep = FrictionalReport{};
      rep->mobilisation_histogram.assign(10, 0);
      count.assign(n_, 0);
    }
    const auto& pairs = list_.pairs();
    PairGeometry g;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const std::size_t i = pairs[p].i, j = pairs[p].j;
      if (!Touching(p, &g)) continue;
      const Vec3 &d = g.d, &n = g.n;
      const double radsum = g.radsum, delta = g.delta, sd = g.sd, fn = g.fn;
      double kt = kernel::MindlinStiffness(kt_pre_, g.a);
      double fcrit = mu_ * fn;
      const bool use_frozen = frozen_on_ && frozen_[p].valid;
      if (use_frozen) {
        kt = frozen_[p].kt;
        fcrit = std::min(fcrit, frozen_[p].fcrit);  // an unloading contact's cap follows F_n down
      }
      // Relative displacement since the committed state (translations, the cell's strain) and
      // the rotation increments at the contact point.
      const Vec3 du = (x[i] - base0(i)) - (x[j] - base0(j)) + dh_ * shift_[p];
      const Vec3 wr = R[i] * theta_[i] + R[j] * theta_[j];
      const Vec3 dut = kernel::TangentialPart(du, n, wr);
      Vec3 h = hc_[p];
      if (use_frozen)
        h = frozen_[p].h;
      else
        kernel::RotateIntoTangentPlane(h, n, kernel::kFrameEpsilon * fcrit);
      h -= kt * dut;
      Vec3 ft = h;
      const Vec3 trial = h;
      const bool sliding = kernel::CoulombCap(ft, h, 0.0, Vec3::Zero(), fcrit);
      const Vec3 f = fn * n + ft;
      force_[i] += f;
      force_[j] -= f;
      const Vec3 tor = n.cross(ft);
      torque_[i] -= R[i] * tor;
      torque_[j] -= R[j] * tor;
      sum_fn += fn;
      max_ov = std::max(max_ov, delta / (0.5 * radsum));
      sum_kn += kernel::HertzStiffness(hk_[p].c2, sd);
      ++nc;
      if (out) {
        Contact c;
        c.i = Index(i);
        c.j = Index(j);
        c.shift = -shift_[p];  // r_j image = x_j + h shift; d = x_i - that
        c.normal_force = fn;
        c.tangential = ft;
        out->push_back(c);
      }
      if (detail) {
        FrictionalContact fc;
        fc.i = i;
        fc.j = j;
        fc.branch = d;
        fc.normal_force = fn;
        fc.normal_stiffness = kernel::HertzStiffness(hk_[p].c2, sd);
        fc.tangential_stiffness = kt;
        fc.tangential = ft;
        fc.sliding = mu_ > 0.0 && fcrit > 0.0 && ft.norm() >= kSlidingFraction * fcrit;
        detail->push_back(fc);
      }
      if (dissipated && sliding && kt > 0.0) *dissipated += fcrit * (trial - ft).norm() / kt;
      if (rep) {
        ++count[i];
        ++count[j];
        rep->elastic_normal += kernel::HertzEnergy(hk_[p].c815, delta, sd);
        if (kt > 0.0) rep->elastic_tangential += 0.5 * ft.squaredNorm() / kt;
        for (int aa = 0; aa < 3; ++aa)
          for (int b = 0; b < 3; ++b) rep->stress(aa, b) += f[aa] * d[b];
        if (mu_ > 0.0 && fcrit > 0.0) {
          const double m = ft.norm() / fcrit;
          rep->max_mobilisation = std::max(rep->max_mobilisation, m);
          rep->mobilisation_histogram[std::min<std::size_t>(9, std::size_t(std::max(0.0, m) * 10.0))]++;
          if (m >= kSlidingFraction) ++rep->sliding;
        }
      }
    }
    n_contacts_ = nc;
    max_overlap_ = max_ov;
    mean_fn_ = nc ? sum_fn / double(nc) : 0.0;
    mean_kn_ = nc ? sum_kn / double(nc) : 0.0;
    if (rep) {
      rep->contacts = nc;
      rep->mean_normal_force = mean_fn_;
      const double V = current_.box.Volume();
      rep->stress /= V;
      rep->pressure = rep->stress.trace() / 3.0;
      rep->phi = current_.PackingFraction();
      rep->z = n_ ? 2.0 * double(nc) / double(n_) : 0.0;
      // Frictional rattlers: fewer than 2 contacts, removed recursively.
      std::vector<std::vector<std::size_t>> adj(n_);
      for (std::size_t p = 0; p < pairs.size(); ++p) {
        const std::size_t a = pairs[p].i, b = pairs[p].j;
        const Vec3 dd = x[a] - x[b] + h1_ * shift_[p];
        if (dd.squaredNorm() < (R[a] + R[b]) * (R[a] + R[b])) {
          adj[a].push_back(b);
          adj[b].push_back(a);
        }
      }
      std::vector<char> rattler(n_, 0);
      std::vector<int> cnt = count;
      std::vector<std::size_t> queue;
      for (std::size_t i = 0; i < n_; ++i)
        if (cnt[i] < 2) {
          rattler[i] = 1;
          queue.push_back(i);
        }
      while (!queue.empty()) {
        const std::size_t i = queue.back();
        queue.pop_back();
        for (std::size_t o : adj[i])
          if (!rattler[o] && --cnt[o] < 2) {
            rattler[o] = 1;
            queue.push_back(o);
          }
      }
      std::size_t nr = 0, links = 0;
      for (std::size_t i = 0; i < n_; ++i) {
        nr += rattler[i];
        if (!rattler[i])
          for (std::size_t o : adj[i]) links += !rattler[o];
      }
      links /= 2;
      rep->rattlers = nr;
      rep->z_nonrattler = n_ > nr ? 2.0 * double(links) / double(n_ - nr) : 0.0;
      double rf = 0.0, rt = 0.0;
      for (std::size_t i = 0; i < n_; ++i) {
        rf = std::max(rf, force_[i].norm());
        rt = std::max(rt, torque_[i].norm() / R[i]);
      }
      rep->residual_force = mean_fn_ > 0.0 ? rf / mean_fn_ : 0.0;
      rep->residual_torque = mean_fn_ > 0.0 ? rt / mean_fn_ : 0.0;
    }
  }

  // Freezing (the fixed point of the slip set): the Mindlin stiffness k_t, the cap mu F_n and the
  // stored spring rotated into the tangent plane, of every touching pair at the current
  // configuration, are held while FIRE runs, so the tangential forces derive from a potential
  // (the Huber function of the tangential displacement, whose gradient is the return-mapped
  // force) and FIRE, which needs a downhill direction, cannot orbit as it does in the
  // non-conservative field of a cap that follows F_n(delta). Unfreeze() goes back to the live law.
  void Freeze() {
    frozen_on_ = false;
    if (list_.Update(current_)) Rebuild();
    frozen_map_.clear();
    const auto& pairs = list_.pairs();
    PairGeometry g;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      if (!Touching(p, &g)) continue;
      Frozen f;
      f.valid = true;
      f.kt = kernel::MindlinStiffness(kt_pre_, g.a);
      f.fcrit = mu_ * g.fn;
      f.h = hc_[p];
      kernel::RotateIntoTangentPlane(f.h, g.n, kernel::kFrameEpsilon * f.fcrit);
      const std::size_t i = pairs[p].i, j = pairs[p].j;
      frozen_map_[Key(i, j, n_)] = f;
    }
    frozen_on_ = true;
    MapFrozen();
  }
  void Unfreeze() { frozen_on_ = false; }

  // Re-reference: the current configuration becomes the reference of the rest of the increment,
  // as if it were committed there without balance (no further strain). Every touching pair's
  // spring becomes its present tangential force (after the cap), the slip so far is dissipated,
  // and the displacements and rotation increments start again from zero. The forces at the
  // current configuration do not change. Used when the slip-set fixed point cycles in a
  // rearrangement: the history then follows the path in pieces, as the DEM's does step by step,
  // instead of the chord from the committed state.
  void Rereference() {
    const bool frozen = frozen_on_;
    frozen_on_ = false;
    std::vector<Contact> contacts;
    double diss = 0.0;
    Evaluate(&contacts, nullptr, &diss);
    dissipated_ += diss;
    hist_.clear();
    for (const Contact& c : contacts) hist_[Key(std::size_t(c.i), std::size_t(c.j), n_)] = c.tangential;
    base0_ = current_.position;
    h0_ = h1_;
    dh_.setZero();
    if (theta_acc_.size() != n_) theta_acc_.assign(n_, Vec3::Zero());
    for (std::size_t i = 0; i < n_; ++i) {
      theta_acc_[i] += theta_[i];
      theta_[i].setZero();
    }
    Rebuild();
    frozen_on_ = frozen;
  }

  // The increment's result into `st`: positions (wrapped), rotations, cell, history.
  double Commit(State& st, FrictionalReport* rep) {
    std::vector<Contact> contacts;
    double dissipated = 0.0;
    Evaluate(&contacts, rep, &dissipated);
    st.packing.box = current_.box;
    for (std::size_t i = 0; i < n_; ++i) st.packing.position[i] = current_.box.Wrap(current_.position[i]);
    if (st.rotation.size() != n_) st.rotation.assign(n_, Vec3::Zero());
    if (theta_acc_.empty())
      for (std::size_t i = 0; i < n_; ++i) st.rotation[i] += theta_[i];
    else
      for (std::size_t i = 0; i < n_; ++i) st.rotation[i] += theta_acc_[i] + theta_[i];
    // Contacts sorted by (i, j); shifts re-expressed for the wrapped positions.
    for (Contact& c : contacts) {
      const Vec3 d = st.packing.box.MinimumImage(st.packing.position[c.i] - st.packing.position[c.j]);
      const Vec3 s = st.packing.box.h_inv() * (st.packing.position[c.i] - st.packing.position[c.j] - d);
      for (int k = 0; k < 3; ++k) c.shift[k] = std::round(s[k]) + 0.0;
    }
    std::sort(contacts.begin(), contacts.end(),
              [](const Contact& a, const Contact& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
    st.contacts = std::move(contacts);
    st.law = ContactLaw{ContactLaw::kHertz, material_};
    return dissipated_ + dissipated;
  }

 private:
  // Pair p of the Verlet list at the current positions: the unit normal n (from j to i), the
  // overlap delta, the Hertz force F_n and contact radius a; false when it does not touch.
  struct PairGeometry {
    Vec3 d = Vec3::Zero(), n = Vec3::Zero();  // d = x_i - x_j(image)
    double radsum = 0.0, delta = 0.0, sd = 0.0, fn = 0.0, a = 0.0;  // sd = sqrt(delta)
  };
  bool Touching(std::size_t p, PairGeometry* g) const {
    const auto& pr = list_.pairs()[p];
    const std::vector<double>& R = current_.radius;
    const std::vector<Vec3>& x = current_.position;
    const Vec3& d = g->d = x[pr.i] - x[pr.j] + h1_ * shift_[p];
    g->radsum = R[pr.i] + R[pr.j];
    const double r2 = d.squaredNorm();
    if (!(r2 < g->radsum * g->radsum)) return false;
    const double r = std::sqrt(r2);
    g->n = d * (1.0 / r);
    g->delta = g->radsum - r;
    g->sd = std::sqrt(g->delta);
    g->fn = kernel::HertzForce(hk_[p].c43, g->delta, g->sd);
    g->a = kernel::HertzContactRadius(hk_[p].srstar, g->sd);
    return true;
  }

  // Committed position of grain i carried affinely (the reference of its displacement).
  const Vec3& base0(std::size_t i) const { return base0_[i]; }

  void Rebuild() {
    const auto& pairs = list_.pairs();
    shift_.resize(pairs.size());
    hc_.resize(pairs.size());
    hk_.resize(pairs.size());
    const std::vector<double>& R = current_.radius;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const std::size_t i = pairs[p].i, j = pairs[p].j;
      const Vec3 raw = current_.position[i] - current_.position[j];
      const Vec3 d = current_.box.MinimumImage(raw);
      Vec3 s = h1_.inverse() * (d - raw);
      for (int k = 0; k < 3; ++k) s[k] = std::round(s[k]);
      shift_[p] = s;
      const auto it = hist_.find(Key(i, j, n_));
      hc_[p] = it == hist_.end() ? Vec3::Zero() : it->second;
      hk_[p] = kernel::MakeHertzConstants(e_star_, std::sqrt(EffectiveRadius(R[i], R[j])));
    }
    MapFrozen();
  }

  void MapFrozen() {
    const auto& pairs = list_.pairs();
    frozen_.assign(pairs.size(), Frozen{});
    if (!frozen_on_) return;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const auto it = frozen_map_.find(Key(pairs[p].i, pairs[p].j, n_));
      if (it != frozen_map_.end()) frozen_[p] = it->second;
    }
  }

  struct Frozen {
    bool valid = false;
    double kt = 0.0, fcrit = 0.0;
    Vec3 h = Vec3::Zero();
  };
  bool frozen_on_ = false;
  std::vector<Frozen> frozen_;
  std::unordered_map<std::uint64_t, Frozen> frozen_map_;

  std::size_t n_;
  double mu_;
  Material material_;  // the law every committed state records (State::law)
  Mat3 h0_, h1_, dh_;
  Packing current_;
  std::vector<Vec3> base0_,  // committed positions X: du = (x_i - X_i) - (x_j - X_j) + (h1 - h0) s
       theta_, force_, torque_;
  std::vector<Vec3> theta_acc_;  // rotation increments before the last Rereference (empty: none)
  double dissipated_ = 0.0;      // slip dissipated at Rereference calls [J]
  double e_star_ = 0.0, kt_pre_ = 0.0, l_ = 0.0;
  std::unordered_map<std::uint64_t, Vec3> hist_;
  VerletList list_;
  std::vector<Vec3> shift_, hc_;
  std::vector<kernel::HertzPairConstants> hk_;
  double mean_fn_ = 0.0, mean_kn_ = 0.0, max_overlap_ = 0.0;
  std::size_t n_contacts_ = 0;
};

// max_i max(|F_i|, |T_i| / R_i) / <F_n>; 0 when no contact is left or every overlap is below
// unjammed_overlap (a gas: the remnant overlaps close as a power law, nothing to balance).
double Residual(const Increment& inc, const std::vector<double>& R, double unjammed_overlap) {
  if (inc.contacts() == 0 || inc.max_overlap() < unjammed_overlap) return 0.0;
  double m = 0.0;
  for (std::size_t i = 0; i < inc.size(); ++i)
    m = std::max({m, inc.force()[i].norm(), inc.torque()[i].norm() / R[i]});
  return m / inc.mean_normal_force();
}

// A progress line of the frictional stage to the caller's reporter (none: true). False when the
// caller stops the run; `s` then ends kUserStopped.
bool Progressed(Reporter* reporter, const std::string& line, FrictionalSummary& s, double fraction = -1.0) {
  if (!reporter || reporter->OnProgress(Progress{"frictional", fraction, line})) return true;
  s.termination = Termination::kUserStopped;
  s.message = "stopped by the caller";
  return false;
}

// The cycle watch of the outer fixed point (FrictionalOptions::rereference_after): Refrozen,
// called with the live residual at each refreeze, is true when the increment should be
// re-referenced: `after` refreezes in a row without the live residual falling below half the
// lowest seen since the start or the last re-reference.
struct CycleWatch {
  int after = 0;  // 0: never
  double best = std::numeric_limits<double>::infinity();
  int stuck = 0;
  bool Refrozen(double live) {
    if (live < 0.5 * best) {
      best = live;
      stuck = 0;
      return false;
    }
    if (after <= 0 || ++stuck < after) return false;
    best = live;  // the forces, hence the live residual, are the same after the re-reference
    stuck = 0;
    return true;
  }
};

// The outer fixed point's step, once a frozen problem is solved to `target`: the live law at the
// current configuration. True when it balances (residual < tol). Otherwise the law is frozen
// again there (after a re-reference when `watch` sees the fixed point cycle), `target` becomes
// half the live residual (never below tol) and `residual` is the refrozen law's. Both minimisers
// call it.
bool CheckLiveAndRefreeze(Increment& inc, const std::vector<double>& R, const FrictionalOptions& options,
                          double tol, CycleWatch& watch, FrictionalSummary& sum, double& target, double& residual) {
  inc.Unfreeze();
  inc.Evaluate();
  residual = Residual(inc, R, options.unjammed_overlap);
  if (residual < tol) return true;
  ++sum.refreezes;
  if (watch.Refrozen(residual)) {
    inc.Rereference();
    ++sum.rereferences;
  }
  target = std::max(tol, 0.5 * residual);
  inc.Freeze();
  inc.Evaluate();
  residual = Residual(inc, R, options.unjammed_overlap);
  return false;
}

// The frozen problems by L-BFGS (FrictionalOptions::Method::kLbfgs), with the outer fixed point
// of the slip set as in the FIRE loop: each time the frozen residual is below `target` the live
// law is checked, and the law frozen again (memory kept) until the live residual is below tol.
// Generalised coordinates q = (x_i, R_i theta_i) / l, generalised forces (F_i, T_i / R_i) / f0.
// `it` counts force evaluations; on return `residual` is that of the last evaluation (live
// when below tol).
void LbfgsLoop(const FrictionalOptions& options, Increment& inc, const std::vector<double>& R, double f0, double l,
               double tol, Reporter* reporter, double& target, double& residual, std::int64_t& it,
               CycleWatch& watch, FrictionalSummary& sum) {
  const std::size_t n = inc.size(), m = 2 * n;
  const int mem = std::max(1, options.lbfgs_memory);
  std::vector<Vec3>& x = inc.position();
  std::vector<Vec3>& th = inc.theta();
  std::vector<Vec3> g(m), gn(m), d(m), x0(n), th0(n);
  std::vector<std::vector<Vec3>> S(mem, std::vector<Vec3>(m)), Y(mem, std::vector<Vec3>(m));
  std::vector<double> rho(mem, 0.0), a(mem, 0.0);
  int stored = 0, newest = -1;
  auto gen = [&](std::vector<Vec3>& out) {
    for (std::size_t i = 0; i < n; ++i) {
      out[i] = inc.force()[i] * (1.0 / f0);
      out[n + i] = inc.torque()[i] * (1.0 / (R[i] * f0));
    }
  };
  // The vectors as 3m contiguous doubles (Vec3 is three doubles), for the packed loops.
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");
  const std::size_t md = 3 * m;
  auto raw = [](auto& u) { return u.data()->data(); };  // double* or const double*
  auto dot = [md, raw](const std::vector<Vec3>& u, const std::vector<Vec3>& v) { return vec::Dot(raw(u), raw(v), md); };
  gen(g);
  std::int64_t next_report = 10000;
  const double c1 = 1e-4;
  for (;;) {
    if (residual < target) {
      if (CheckLiveAndRefreeze(inc, R, options, tol, watch, sum, target, residual)) return;
      ++it;
      gen(g);
      if (residual < target) continue;
    }
    if (it >= options.max_iterations) {
      sum.termination = Termination::kIterationBudget;
      sum.message = "L-BFGS evaluation budget exhausted at residual " + std::to_string(residual);
      return;
    }
    if (reporter && it >= next_report) {
      next_report = it + 10000;
      if (!Progressed(reporter, "L-BFGS evaluation " + std::to_string(it) + ", residual " + std::to_string(residual), sum))
        return;
    }
    // Direction d = H g (two-loop recursion; y = g_old - g_new, the change of the gradient).
    d = g;
    vec::TwoLoop(
        raw(d), md, stored, newest, mem, rho.data(), a.data(), [&](int i) { return raw(S[i]); },
        [&](int i) { return raw(Y[i]); },
        [&](double* dd) {
          double gamma = 1.0;
          if (stored > 0) {
            const double yy = dot(Y[newest], Y[newest]);
            if (yy > 0.0) gamma = 1.0 / (rho[newest] * yy);
          }
          vec::ScaleTo(dd, gamma, dd, md);
        });
    double g0 = -dot(g, d);
    if (!(g0 < 0.0)) {  // not downhill: forget the memory, steepest descent
      stored = 0;
      d = g;
      g0 = -dot(g, d);
      if (!(g0 < 0.0)) {
        sum.termination = Termination::kFailure;
        sum.message = "L-BFGS: no downhill direction at residual " + std::to_string(residual);
        return;
      }
    }
    double dmax = 0.0;
    for (std::size_t i = 0; i < n; ++i) dmax = std::max({dmax, d[i].norm(), d[n + i].norm()});
    double alpha = dmax > options.lbfgs_max_step ? options.lbfgs_max_step / dmax : 1.0;
    x0 = x;
    th0 = th;
    bool accepted = false;
    for (int trial = 0; trial < 30 && it < options.max_iterations; ++trial) {
      for (std::size_t i = 0; i < n; ++i) {
        x[i] = x0[i] + (alpha * l) * d[i];
        th[i] = th0[i] + (alpha * l / R[i]) * d[n + i];
      }
      inc.Evaluate();
      ++it;
      residual = Residual(inc, R, options.unjammed_overlap);
      gen(gn);
      const double g1 = -dot(gn, d);
      if (residual < target || (std::isfinite(g1) && 0.5 * (g0 + g1) <= c1 * g0)) {
        accepted = true;
        break;
      }
      const double f = (std::isfinite(g1) && g1 > g0) ? -g0 / (g1 - g0) : 0.1;
      alpha *= std::clamp(f, 0.1, 0.5);
    }
    if (!accepted) {  // back to the start of the line, memory cleared
      x = x0;
      th = th0;
      inc.Evaluate();
      ++it;
      residual = Residual(inc, R, options.unjammed_overlap);
      stored = 0;
      continue;
    }
    // The pair (s, y) = (alpha d, g - gn) when s.y > 0.
    {
      const int sl = (newest + 1) % mem;
      for (std::size_t k = 0; k < m; ++k) {
        S[sl][k] = alpha * d[k];
        Y[sl][k] = g[k] - gn[k];
      }
      const double sy = dot(S[sl], Y[sl]);
      if (sy > 0.0 && std::isfinite(sy)) {
        rho[sl] = 1.0 / sy;
        newest = sl;
        stored = std::min(stored + 1, mem);
      }
    }
    std::swap(g, gn);
  }
}

// The solver work of one increment (undone or committed) into a protocol's summary.
void AddWork(FrictionalSummary& total, const FrictionalSummary& s) {
  total.iterations += s.iterations;
  total.refreezes += s.refreezes;
  total.rereferences += s.rereferences;
}

void CheckState(const FrictionalOptions& o, const State& st) {
  std::string why;
  if (!o.IsValid(&why)) throw Error(why);
  if (!st.IsValid(&why)) throw Error(why);
  if (st.packing.size() == 0) throw Error("frictional stage: the packing has no grains");
  if (!st.packing.box.IsUpperTriangular()) throw Error("frictional stage: the cell must be in LAMMPS's upper-triangular form");
}

// A prescribed motion added to an increment's displacements and rotations (Error for sizes
// other than 0 or N, or a non-finite result).
void ApplyMotion(const FrictionalMotion& motion, Increment& inc) {
  const std::size_t n = inc.size(), nd = motion.displacement.size(), nr = motion.rotation.size();
  if ((nd != 0 && nd != n) || (nr != 0 && nr != n))
    throw Error("frictional stage: a prescribed motion needs one displacement and one rotation per grain (or none)");
  for (std::size_t i = 0; i < nd; ++i) inc.position()[i] += motion.displacement[i];
  for (std::size_t i = 0; i < nr; ++i) inc.theta()[i] += motion.rotation[i];
  for (std::size_t i = 0; i < nd; ++i)
    if (!inc.position()[i].allFinite()) throw Error("frictional stage: a prescribed displacement is not finite");
  for (std::size_t i = 0; i < nr; ++i)
    if (!inc.theta()[i].allFinite()) throw Error("frictional stage: a prescribed rotation is not finite");
}

void CheckDeformation(const Mat3& deformation) {
  if (!deformation.allFinite() || !(deformation.determinant() > 0.0) || deformation(1, 0) != 0.0 ||
      deformation(2, 0) != 0.0 || deformation(2, 1) != 0.0)
    throw Error("frictional stage: the deformation must be finite, upper triangular, with a positive determinant");
}

}  // namespace

bool FrictionalOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  std::string m;
  if (!material.IsValid(&m))
    s << m;
  else if (!std::isfinite(force_tolerance) || !(force_tolerance > 0.0))
    s << "frictional stage: force tolerance must be finite and > 0 (got " << force_tolerance << ")";
  else if (!std::isfinite(roundoff_factor) || roundoff_factor < 0.0)
    s << "frictional stage: round-off factor must be finite and >= 0 (got " << roundoff_factor << ")";
  else if (!std::isfinite(unjammed_overlap) || unjammed_overlap < 0.0 || unjammed_overlap > 1e-3)
    s << "frictional stage: unjammed overlap must be in [0, 1e-3] (got " << unjammed_overlap << ")";
  else if (max_iterations <= 0)
    s << "frictional stage: max iterations must be > 0 (got " << max_iterations << ")";
  else if (method != Method::kLbfgs && method != Method::kFire)
    s << "frictional stage: unknown minimiser";
  else if (lbfgs_memory <= 0)
    s << "frictional stage: L-BFGS memory must be > 0 (got " << lbfgs_memory << ")";
  else if (!std::isfinite(lbfgs_max_step) || !(lbfgs_max_step > 0.0))
    s << "frictional stage: L-BFGS max step must be finite and > 0 (got " << lbfgs_max_step << ")";
  else if (!std::isfinite(verlet_skin) || !(verlet_skin > 0.0))
    s << "frictional stage: Verlet skin must be finite and > 0 mean radii (got " << verlet_skin << ")";
  else if (!std::isfinite(checkpoint_seconds) || checkpoint_seconds < 0.0)
    s << "frictional stage: checkpoint interval must be finite and >= 0 s (got " << checkpoint_seconds << ")";
  else if (rereference_after < 0)
    s << "frictional stage: re-reference after must be >= 0 refreezes (got " << rereference_after << ")";
  else if (!(fire.dt_start > 0.0) || !(fire.dt_max >= fire.dt_start) || !(fire.dt_min > 0.0) ||
           !(fire.dt_min <= fire.dt_start) || !(fire.max_displacement > 0.0))
    s << "frictional stage: FIRE time steps must satisfy 0 < dt_min <= dt_start <= dt_max, max displacement > 0";
  if (s.str().empty()) return true;
  if (why) *why = s.str();
  return false;
}

std::string FrictionalSummary::BriefReport() const {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%s; %lld increments, %lld solver steps; phi %.6f, p = %.6g Pa, Z = %.4f (Z' = %.4f, %zu rattlers), "
                "%zu contacts (%zu sliding), residual force %.2e torque %.2e, dissipated %.4g J, %.2f s",
                TerminationName(termination), static_cast<long long>(increments), static_cast<long long>(iterations),
                report.phi, report.pressure, report.z, report.z_nonrattler, report.rattlers, report.contacts,
                report.sliding, report.residual_force, report.residual_torque, dissipated, seconds);
  std::string s = buf;
  if (!message.empty()) s += " (" + message + ")";
  return s;
}

FrictionalReport FrictionalForces(const FrictionalOptions& options, const State& state) {
  CheckState(options, state);
  Increment inc(options, state, Mat3::Identity());
  FrictionalReport rep;
  inc.Evaluate(nullptr, &rep);
  return rep;
}

std::vector<FrictionalContact> FrictionalContacts(const FrictionalOptions& options, const State& state) {
  CheckState(options, state);
  Increment inc(options, state, Mat3::Identity());
  std::vector<FrictionalContact> out;
  inc.Evaluate(nullptr, nullptr, nullptr, &out);
  std::sort(out.begin(), out.end(), [](const FrictionalContact& a, const FrictionalContact& b) {
    return a.i != b.i ? a.i < b.i : a.j < b.j;
  });
  return out;
}

GrainForces FrictionalGrainForces(const FrictionalOptions& options, const State& state, const Mat3& deformation,
                                  const FrictionalMotion& motion) {
  CheckState(options, state);
  CheckDeformation(deformation);
  Increment inc(options, state, deformation);
  ApplyMotion(motion, inc);
  inc.Evaluate();
  return GrainForces{inc.force(), inc.torque()};
}

FrictionalSummary FrictionalIncrement(const FrictionalOptions& options, const Mat3& deformation, State& state,
                                      Reporter* reporter, const FrictionalMotion* motion) {
  const auto t0 = std::chrono::steady_clock::now();
  CheckState(options, state);
  CheckDeformation(deformation);
  Increment inc(options, state, deformation);
  const std::size_t n = inc.size();
  const std::vector<double>& R = state.packing.radius;
  const FireParameters& fp = options.fire;
  const double l = state.packing.MeanRadius();
  FrictionalSummary sum;
  if (motion) {
    ApplyMotion(*motion, inc);
    if (!motion->equilibrate) {
      FrictionalSummary kin;
      kin.increments = 1;
      kin.dissipated = inc.Commit(state, &kin.report);
      kin.seconds = Since(t0);
      return kin;
    }
  }
  // Generalised coordinates q = (x_i, R_i theta_i) in units of l; forces (F_i, T_i / R_i) in f0.
  inc.Evaluate();
  double kref = inc.mean_stiffness();
  if (!(kref > 0.0)) kref = 2.0 * EffectiveYoungModulus(options.material) * l * 1e-3;
  const double f0 = kref * l;
  std::vector<Vec3> v(2 * n, Vec3::Zero()), g(2 * n);
  double dt = fp.dt_start, alpha = fp.alpha_start;
  std::int64_t npos = 0, nneg = 0;
  std::vector<Vec3>& x = inc.position();
  std::vector<Vec3>& th = inc.theta();
  auto gen = [&]() {
    for (std::size_t i = 0; i < n; ++i) {
      g[i] = inc.force()[i] * (1.0 / f0);
      g[n + i] = inc.torque()[i] * (1.0 / (R[i] * f0));
    }
  };
  // FIRE on the frozen law; each time it converges there, the live law is checked and, if the
  // slip set or the caps moved, frozen again at the new configuration (the outer fixed point).
  inc.Freeze();
  inc.Evaluate();
  double residual = Residual(inc, R, options.unjammed_overlap);
  // The tolerance, or the round-off floor when that is higher: positions of magnitude L carry
  // overlaps to eps L only, so forces to eps L k_n, i.e. eps L <k_n> / <F_n> of <F_n> (near
  // jamming, where the overlaps are tiny, far above 1e-9).
  const Vec3 lengths = state.packing.box.Lengths();
  const double floor =
      inc.mean_normal_force() > 0.0
          ? options.roundoff_factor * std::numeric_limits<double>::epsilon() * lengths.maxCoeff() *
                inc.mean_stiffness() / inc.mean_normal_force()
          : 0.0;
  const double tol = std::max(options.force_tolerance, floor);
  // Inexact outer iteration: the frozen problem is solved only to half the live law's residual
  // at the last freeze (never below tol), then the law is checked and frozen again. Solving each
  // frozen problem to tol cost 5x more FIRE steps (N = 1000, 1e5 -> 1e6 Pa: factor 1 (to tol)
  // 333k steps, 0.1 60k, 0.3 29k, 0.5 30k, 0.9 17k steps but 2713 refreezes; +0.2 % in phi: 0.1
  // 13.6k, 0.3 12.4k, 0.5 5.3k).
  double target = std::max(tol, 0.5 * residual);
  std::int64_t it = 0;
  CycleWatch watch{options.rereference_after};
  if (options.method == FrictionalOptions::Method::kLbfgs)
    LbfgsLoop(options, inc, R, f0, l, tol, reporter, target, residual, it, watch, sum);
  else
    for (;; ++it) {
    if (residual < target) {
      if (CheckLiveAndRefreeze(inc, R, options, tol, watch, sum, target, residual)) break;
      if (residual < target) continue;
    }
    if (it >= options.max_iterations) {
      sum.termination = Termination::kIterationBudget;
      sum.message = "FIRE step budget exhausted at residual " + std::to_string(residual);
      break;
    }
    if (reporter && it % 10000 == 0 && it > 0 &&
        !Progressed(reporter, "FIRE step " + std::to_string(it) + ", residual " + std::to_string(residual), sum))
      break;
    gen();
    double P = 0.0, vn2 = 0.0, gn2 = 0.0;
    for (std::size_t k = 0; k < 2 * n; ++k) {
      P += g[k].dot(v[k]);
      vn2 += v[k].squaredNorm();
      gn2 += g[k].squaredNorm();
    }
    if (P > 0.0) {
      ++npos;
      nneg = 0;
      if (npos > fp.n_delay) {
        dt = std::min(dt * fp.f_inc, fp.dt_max);
        alpha *= fp.f_alpha;
      }
    } else {
      npos = 0;
      if (++nneg > fp.max_uphill) {
        sum.termination = Termination::kFailure;
        sum.message = "FIRE: too many uphill steps at residual " + std::to_string(residual);
        break;
      }
      if (!(fp.initial_delay && it < fp.n_delay)) {
        dt = std::max(dt * fp.f_dec, fp.dt_min);
        alpha = fp.alpha_start;
      }
      if (fp.half_step_back)
        for (std::size_t i = 0; i < n; ++i) {
          x[i] -= (0.5 * dt * l) * v[i];
          th[i] -= (0.5 * dt * l / R[i]) * v[n + i];
        }
      std::fill(v.begin(), v.end(), Vec3::Zero());
      vn2 = 0.0;
    }
    // Semi-implicit Euler with FIRE's mixing.
    for (std::size_t k = 0; k < 2 * n; ++k) v[k] += dt * g[k];
    vn2 = 0.0;
    for (std::size_t k = 0; k < 2 * n; ++k) vn2 += v[k].squaredNorm();
    const double mix = gn2 > 0.0 ? alpha * std::sqrt(vn2 / gn2) : 0.0;
    for (std::size_t k = 0; k < 2 * n; ++k) v[k] = (1.0 - alpha) * v[k] + mix * g[k];
    for (std::size_t i = 0; i < n; ++i) {
      Vec3 dx = dt * v[i], dr = dt * v[n + i];
      const double m = std::max(dx.norm(), dr.norm());
      if (m > fp.max_displacement) {
        dx *= fp.max_displacement / m;
        dr *= fp.max_displacement / m;
      }
      x[i] += l * dx;
      th[i] += (l / R[i]) * dr;
    }
    inc.Evaluate();
    residual = Residual(inc, R, options.unjammed_overlap);
  }
  sum.iterations = it;
  sum.increments = 1;
  inc.Unfreeze();
  if (residual < tol) {
    sum.termination = Termination::kConverged;
    sum.dissipated = inc.Commit(state, &sum.report);
  } else {
    inc.Evaluate(nullptr, &sum.report);
  }
  sum.seconds = Since(t0);
  return sum;
}

namespace {

// ------------------------------------------------------------ protocol snapshots (checkpoints)
// FrictionalOptions::checkpoint_seconds / resume. A snapshot is the committed state plus, under
// meta[kSnapshotKey], {"key": what must match to resume (protocol, target, step, the options
// that shape a result), "loop": the protocol's own variables, "counters": the summary's counts
// so far, "report": the last report}. Doubles go through JSON exactly (shortest round-trip
// form); an infinite one is stored as null.
constexpr const char* kSnapshotKey = "frictional_protocol";

nlohmann::json ShapingOptionsJson(const FrictionalOptions& o) {
  const FireParameters& f = o.fire;
  return {{"shear_modulus", o.material.shear_modulus},
          {"poisson", o.material.poisson},
          {"density", o.material.density},
          {"friction", o.material.friction},
          {"force_tolerance", o.force_tolerance},
          {"roundoff_factor", o.roundoff_factor},
          {"unjammed_overlap", o.unjammed_overlap},
          {"max_iterations", o.max_iterations},
          {"verlet_skin", o.verlet_skin},
          {"rereference_after", o.rereference_after},
          {"method", static_cast<int>(o.method)},
          {"lbfgs_memory", o.lbfgs_memory},
          {"lbfgs_max_step", o.lbfgs_max_step},
          {"fire", {f.dt_start, f.dt_max, f.dt_min, f.n_delay, f.f_inc, f.f_dec, f.alpha_start, f.f_alpha,
                    f.max_uphill, f.initial_delay, f.half_step_back, f.max_displacement}}};
}

nlohmann::json ExactDouble(double x) { return std::isinf(x) ? nlohmann::json() : nlohmann::json(x); }
double ExactDouble(const nlohmann::json& j) {
  return j.is_null() ? std::numeric_limits<double>::infinity() : j.get<double>();
}

nlohmann::json CountersJson(const FrictionalSummary& s) {
  return {{"iterations", s.iterations}, {"increments", s.increments},     {"refreezes", s.refreezes},
          {"rereferences", s.rereferences}, {"retries", s.retries}, {"dissipated", s.dissipated}};
}
void CountersFromJson(const nlohmann::json& j, FrictionalSummary& s) {
  s.iterations = j.at("iterations").get<std::int64_t>();
  s.increments = j.at("increments").get<std::int64_t>();
  s.refreezes = j.at("refreezes").get<std::int64_t>();
  s.rereferences = j.at("rereferences").get<std::int64_t>();
  s.retries = j.at("retries").get<std::int64_t>();
  s.dissipated = j.at("dissipated").get<double>();
}

// The inverse of FrictionalReportJson (null, for a NaN figure, back to NaN).
FrictionalReport ReportFromJson(const nlohmann::json& j) {
  auto d = [&](const char* k) { return j.at(k).is_null() ? std::nan("") : j.at(k).get<double>(); };
  FrictionalReport r;
  r.phi = d("phi");
  r.pressure = d("pressure_pa");
  const nlohmann::json& sig = j.at("stress_pa");
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) r.stress(a, b) = sig.at(a).at(b).is_null() ? std::nan("") : sig.at(a).at(b).get<double>();
  r.contacts = j.at("contacts").get<std::size_t>();
  r.sliding = j.at("sliding").get<std::size_t>();
  r.rattlers = j.at("rattlers").get<std::size_t>();
  r.z = d("z");
  r.z_nonrattler = d("z_nonrattler");
  r.mean_normal_force = d("mean_normal_force_n");
  r.residual_force = d("residual_force");
  r.residual_torque = d("residual_torque");
  r.max_mobilisation = d("max_mobilisation");
  r.mobilisation_histogram = j.at("mobilisation_histogram").get<std::vector<std::size_t>>();
  r.elastic_normal = d("elastic_normal_j");
  r.elastic_tangential = d("elastic_tangential_j");
  return r;
}

// The snapshot a resumed protocol continues from (nullptr when not resuming); Error when the
// state holds none, or one whose key differs from this run's. Removes it from the state's meta.
nlohmann::json TakeSnapshot(const FrictionalOptions& options, State& state, const nlohmann::json& key) {
  if (!options.resume) return nullptr;
  if (!state.meta.is_object() || !state.meta.contains(kSnapshotKey) || !state.meta[kSnapshotKey].is_object())
    throw Error("frictional stage: resume: the state holds no protocol snapshot (meta." + std::string(kSnapshotKey) +
                ": not a checkpoint of the frictional stage)");
  nlohmann::json snap = state.meta[kSnapshotKey];
  if (!snap.contains("key") || snap["key"] != key) {
    const nlohmann::json k = snap.value("key", nlohmann::json::object());
    throw Error("frictional stage: resume: the checkpoint was taken by another protocol, target or set of options "
                "(checkpoint: " + k.value("protocol", std::string("?")) + " " + k.value("target", nlohmann::json()).dump() +
                "; this run: " + key.at("protocol").get<std::string>() + " " + key.at("target").dump() + ")");
  }
  state.meta.erase(kSnapshotKey);
  return snap;
}

// Hands a snapshot of `work` to the reporter when the interval has passed since *last.
void MaybeCheckpoint(const FrictionalOptions& options, Reporter* reporter, const State& work,
                     const nlohmann::json& key, nlohmann::json loop, const FrictionalSummary& total,
                     const FrictionalReport& report, Clock::time_point* last) {
  if (!reporter || !(options.checkpoint_seconds > 0.0) || Since(*last) < options.checkpoint_seconds) return;
  State snap = work;
  if (!snap.meta.is_object()) snap.meta = nlohmann::json::object();
  snap.meta[kSnapshotKey] = {{"key", key},
                             {"loop", std::move(loop)},
                             {"counters", CountersJson(total)},
                             {"report", FrictionalReportJson(report)}};
  reporter->OnCheckpoint(snap);
  *last = Clock::now();
}

}  // namespace

FrictionalSummary FrictionalCompressToPhi(const FrictionalOptions& options, double target_phi, double max_step,
                                          State& state, Reporter* reporter) {
  const auto t0 = std::chrono::steady_clock::now();
  CheckState(options, state);
  if (!std::isfinite(target_phi) || !(target_phi > 0.0) || target_phi > 0.95)
    throw Error("frictional compression: target phi must be in (0, 0.95] (got " + std::to_string(target_phi) + ")");
  if (!std::isfinite(max_step) || !(max_step > 0.0))
    throw Error("frictional compression: max step must be finite and > 0 (got " + std::to_string(max_step) + ")");
  const nlohmann::json key = {
      {"protocol", "phi"}, {"target", target_phi}, {"max_step", max_step}, {"options", ShapingOptionsJson(options)}};
  State work = state;
  const nlohmann::json snap = TakeSnapshot(options, work, key);
  double phi0 = work.packing.PackingFraction();
  long steps = std::max(1L, long(std::ceil(std::fabs(target_phi - phi0) / max_step - 1e-9)));
  FrictionalSummary total;
  double phi_prev = phi0;
  long first = 1;
  if (!snap.is_null()) {  // continue after increment loop.k of the interrupted run
    const nlohmann::json& l = snap.at("loop");
    phi0 = l.at("phi0").get<double>();
    steps = l.at("steps").get<long>();
    first = l.at("k").get<long>() + 1;
    phi_prev = l.at("phi_prev").get<double>();
    CountersFromJson(snap.at("counters"), total);
    total.report = ReportFromJson(snap.at("report"));
  }
  Clock::time_point last_checkpoint = Clock::now();
  for (long k = first; k <= steps; ++k) {
    const double phi_next = k == steps ? target_phi : phi0 + (target_phi - phi0) * double(k) / double(steps);
    const Mat3 F = Mat3::Identity() * std::cbrt(phi_prev / phi_next);
    FrictionalSummary s = FrictionalIncrement(options, F, work, reporter);
    AddWork(total, s);
    total.increments += 1;
    total.dissipated += s.dissipated;
    total.report = s.report;
    if (s.termination != Termination::kConverged) {
      total.termination = s.termination;
      total.message = "increment " + std::to_string(k) + " of " + std::to_string(steps) + " (phi " +
                      std::to_string(phi_next) + "): " + s.message;
      break;
    }
    phi_prev = phi_next;
    MaybeCheckpoint(options, reporter, work, key, {{"phi0", phi0}, {"steps", steps}, {"k", k}, {"phi_prev", phi_prev}},
                    total, total.report, &last_checkpoint);
    if (reporter && !Progressed(reporter, s.BriefReport(), total, double(k) / double(steps))) break;
  }
  state = std::move(work);  // the last committed increment (a failed one is not committed)
  total.seconds = Since(t0);
  return total;
}

namespace {

// The stress-target protocols: isotropic (pressure) or uniaxial (sigma_zz, only Lz and z strained).
FrictionalSummary CompressToStress(const FrictionalOptions& options, double target_pressure,
                                   double pressure_tolerance, double max_step, State& state, Reporter* reporter,
                                   bool uniaxial) {
  const auto t0 = std::chrono::steady_clock::now();
  CheckState(options, state);
  const char* what = uniaxial ? "sigma_zz" : "pressure";
  if (!std::isfinite(target_pressure) || !(target_pressure > 0.0))
    throw Error(std::string("frictional compression: target ") + what + " must be finite and > 0 Pa");
  if (!std::isfinite(pressure_tolerance) || !(pressure_tolerance > 0.0) || !(pressure_tolerance < 1.0))
    throw Error("frictional compression: pressure tolerance must be in (0, 1)");
  if (!std::isfinite(max_step) || !(max_step > 0.0))
    throw Error("frictional compression: max step must be finite and > 0");
  // Below jamming nothing needs balancing: overlaps under 1 % of the target's typical overlap,
  // (p / E*)^(2/3) of the radius, count as a gas (not yet jammed) whatever their residual.
  FrictionalOptions o = options;
  const double e_star = EffectiveYoungModulus(options.material);
  o.unjammed_overlap = std::max(options.unjammed_overlap, 1e-2 * std::pow(target_pressure / e_star, 2.0 / 3.0));
  // An increment over budget is undone and retaken smaller, so the budget here is at most 1e5
  // evaluations: an accepted increment near jamming costs 5k-30k (creeping ones up to ~1e5), a
  // failed one the whole budget. N = 1000, mu = 0.3 to 1e4 Pa, seeds 1-5: 2.84M evaluations with
  // 2e5, 2.22M with 1e5 (faster on four seeds, the same on the fifth), 5e4 worse (seed 2: 889k
  // evaluations and 7 retries against 285k and 1).
  o.max_iterations = std::min<std::int64_t>(options.max_iterations, 100000);
  const nlohmann::json key = {{"protocol", what},
                              {"target", target_pressure},
                              {"tolerance", pressure_tolerance},
                              {"max_step", max_step},
                              {"options", ShapingOptionsJson(options)}};
  FrictionalSummary total;
  State work = state;
  const nlohmann::json snap = TakeSnapshot(options, work, key);
  FrictionalReport cur;
  // Equilibrate the input first (its history may not be in balance); a resumed run did.
  if (snap.is_null()) {
    FrictionalSummary s = FrictionalIncrement(o, Mat3::Identity(), work, reporter);
    AddWork(total, s);
    total.dissipated += s.dissipated;
    if (s.termination != Termination::kConverged) {
      total.termination = s.termination;
      total.message = "equilibrating the input: " + s.message;
      total.report = s.report;
      total.seconds = Since(t0);
      return total;
    }
    cur = s.report;
  }
  const auto measure = [uniaxial](const FrictionalReport& r) { return uniaxial ? r.stress(2, 2) : r.pressure; };
  double phi_a = -1.0, p_a = 0.0;  // the previous committed point with p > 0 (for the secant)
  double cap = max_step;           // largest step still allowed (shrinks on overshoot)
  // The smallest recent increment that went over budget: the cap grows back to half of it at
  // most, and this limit relaxes 1.25x per accepted increment (the network stiffens as it is
  // compressed). Without it the cap doubled back into the failing size every other increment:
  // N = 1000, seed 1, mu = 0.3 to 1e4 Pa spent 4.8M of its 6.75M evaluations in 24 increments
  // over budget (1021 s; 157 s with the limit, 2 over budget).
  double failed = std::numeric_limits<double>::infinity();
  if (!snap.is_null()) {  // continue after the last committed increment of the interrupted run
    const nlohmann::json& l = snap.at("loop");
    phi_a = l.at("phi_a").get<double>();
    p_a = l.at("p_a").get<double>();
    cap = l.at("cap").get<double>();
    failed = ExactDouble(l.at("failed"));
    CountersFromJson(snap.at("counters"), total);
    cur = ReportFromJson(snap.at("report"));
  }
  Clock::time_point last_checkpoint = Clock::now();
  while (std::fabs(measure(cur) / target_pressure - 1.0) > pressure_tolerance) {
    const double phi = cur.phi;
    double dphi = cap;
    const bool above = measure(cur) > target_pressure;
    if (measure(cur) > 0.0 && phi_a > 0.0 && p_a > 0.0 && p_a != measure(cur)) {
      const double slope = (std::log(measure(cur)) - std::log(p_a)) / (phi - phi_a);
      if (slope > 0.0) dphi = (std::log(target_pressure) - std::log(measure(cur))) / slope;
    }
    if (above && !(dphi < 0.0)) dphi = -0.5 * cap;
    if (!above && !(dphi > 0.0)) dphi = cap;
    dphi = std::clamp(dphi, -cap, cap);
    if (std::fabs(dphi) < 1e-12) {
      total.termination = Termination::kFailure;
      total.message = std::string("increments fell below 1e-12 in phi at ") + what + " = " + std::to_string(measure(cur)) + " Pa";
      break;
    }
    State trial = work;
    Mat3 F = Mat3::Identity() * std::cbrt(phi / (phi + dphi));
    if (uniaxial) F = Vec3(1.0, 1.0, phi / (phi + dphi)).asDiagonal();
    FrictionalSummary s = FrictionalIncrement(o, F, trial, reporter);
    AddWork(total, s);
    // An increment that does not reach equilibrium within its budget (near jamming a large
    // strain step rearranges the whole fragile network) is undone and retaken 4 times smaller.
    if (s.termination == Termination::kIterationBudget && std::fabs(dphi) > 1e-9) {
      cap = 0.25 * std::fabs(dphi);
      failed = std::fabs(dphi);
      ++total.retries;
      if (!Progressed(reporter, "increment of " + std::to_string(dphi) + " in phi from " + std::to_string(phi) +
                                    " over budget (" + s.message + "): undone, retaken 4x smaller",
                      total))
        break;
      continue;
    }
    if (s.termination != Termination::kConverged) {
      total.termination = s.termination;
      total.message = "increment at phi " + std::to_string(phi + dphi) + ": " + s.message;
      total.report = s.report;
      break;
    }
    // Overshoot beyond the band on the far side: undo and retake it smaller.
    const bool overshoot = above ? measure(s.report) < target_pressure * (1.0 - pressure_tolerance)
                                 : measure(s.report) > target_pressure * (1.0 + pressure_tolerance);
    if (overshoot && std::fabs(dphi) > 1e-9) {
      cap = 0.5 * std::fabs(dphi);
      continue;
    }
    total.increments += 1;
    total.dissipated += s.dissipated;
    if (measure(cur) > 0.0) {
      phi_a = phi;
      p_a = measure(cur);
    }
    work = std::move(trial);
    cur = s.report;
    cap = std::min({max_step, 2.0 * cap, 0.5 * failed});
    failed *= 1.25;
    MaybeCheckpoint(options, reporter, work, key,
                    {{"phi_a", phi_a}, {"p_a", p_a}, {"cap", cap}, {"failed", ExactDouble(failed)}}, total, cur,
                    &last_checkpoint);
    if (reporter && !Progressed(reporter, s.BriefReport(), total)) break;
  }
  total.report = cur;
  state = std::move(work);
  total.seconds = Since(t0);
  return total;
}

}  // namespace

FrictionalSummary FrictionalCompressToPressure(const FrictionalOptions& options, double target_pressure,
                                               double pressure_tolerance, double max_step, State& state,
                                               Reporter* reporter) {
  return CompressToStress(options, target_pressure, pressure_tolerance, max_step, state, reporter, false);
}

FrictionalSummary FrictionalCompressToSigmaZz(const FrictionalOptions& options, double target_sigma_zz,
                                              double pressure_tolerance, double max_step, State& state,
                                              Reporter* reporter) {
  return CompressToStress(options, target_sigma_zz, pressure_tolerance, max_step, state, reporter, true);
}

nlohmann::json FrictionalReportJson(const FrictionalReport& r) {
  nlohmann::json sig = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) sig.push_back({r.stress(i, 0), r.stress(i, 1), r.stress(i, 2)});
  return {{"phi", r.phi},
          {"pressure_pa", r.pressure},
          {"stress_pa", sig},
          {"contacts", r.contacts},
          {"sliding", r.sliding},
          {"rattlers", r.rattlers},
          {"rattler_rule", "fewer than 2 contacts, recursively"},
          {"z", r.z},
          {"z_nonrattler", r.z_nonrattler},
          {"mean_normal_force_n", r.mean_normal_force},
          {"residual_force", r.residual_force},
          {"residual_torque", r.residual_torque},
          {"max_mobilisation", r.max_mobilisation},
          {"mobilisation_histogram", r.mobilisation_histogram},
          {"elastic_normal_j", r.elastic_normal},
          {"elastic_tangential_j", r.elastic_tangential}};
}

nlohmann::json FrictionalSummaryJson(const FrictionalSummary& s) {
  return {{"termination", TerminationName(s.termination)},
          {"message", s.message},
          {"increments", s.increments},
          {"fire_steps", s.iterations},
          {"refreezes", s.refreezes},
          {"rereferences", s.rereferences},
          {"retries", s.retries},
          {"dissipated_j", s.dissipated},
          {"seconds", s.seconds},
          {"equilibrium", FrictionalReportJson(s.report)}};
}

}  // namespace jampack
