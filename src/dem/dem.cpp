// Cundall–Strack DEM engine (see include/jampack/dem/dem.h for the model and its conventions).
#include "jampack/dem/dem.h"

#include "jampack/contact/hertz.h"
#include "jampack/core/error.h"
#include "jampack/neighbor/verlet_list.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <atomic>
#include <sstream>
#include <thread>

namespace jampack {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kFrameEpsilon = 1e-10;  // LAMMPS pair granular EPSILON (frame update threshold)
}  // namespace

double RayleighTime(const Material& m, double radius) {
  return kPi * radius * std::sqrt(m.density / m.shear_modulus) / (0.1631 * m.poisson + 0.8766);
}

double HertzContactTime(const Material& m, double ri, double rj, double v) {
  const double mi = m.density * 4.0 / 3.0 * kPi * ri * ri * ri;
  const double mj = m.density * 4.0 / 3.0 * kPi * rj * rj * rj;
  const double ms = mi * mj / (mi + mj);
  const double es = EffectiveYoungModulus(m);
  const double rs = EffectiveRadius(ri, rj);
  return 2.87 * std::pow(ms * ms / (rs * es * es * v), 0.2);
}

double TsujiAlpha(double e) {
  const double e2 = e * e, e3 = e2 * e, e4 = e3 * e, e5 = e4 * e, e6 = e5 * e;
  return 1.2728 - 4.2783 * e + 11.087 * e2 - 22.348 * e3 + 27.467 * e4 - 18.022 * e5 + 4.8218 * e6;
}

bool DemOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (threads < 1 || threads > 256)
    s << "dem: threads must be in [1, 256] (got " << threads << ")";
  else if (!std::isfinite(time_step) || time_step < 0.0)
    s << "dem: time step must be finite and >= 0 s (0 = automatic) (got " << time_step << ")";
  else if (!std::isfinite(time_step_fraction) || !(time_step_fraction > 0.0) ||
           time_step_fraction > kDemMaxRayleighFraction)
    s << "dem: automatic time step fraction must be in (0, " << kDemMaxRayleighFraction << "] of the Rayleigh time (got "
      << time_step_fraction << ")";
  else if (steps < 0)
    s << "dem: steps must be >= 0 (got " << steps << ")";
  else if (!std::isfinite(restitution) || !(restitution > 0.0 && restitution <= 1.0))
    s << "dem: restitution coefficient must be in (0, 1] (got " << restitution << ")";
  else if (!std::isfinite(tangential_damping) || tangential_damping < 0.0)
    s << "dem: tangential damping ratio must be finite and >= 0 (got " << tangential_damping << ")";
  else if (!std::isfinite(global_damping) || global_damping < 0.0)
    s << "dem: global damping must be finite and >= 0 1/s (got " << global_damping << ")";
  else if (!std::isfinite(spin_damping_ratio) || spin_damping_ratio < 0.0)
    s << "dem: spin damping ratio must be finite and >= 0 (got " << spin_damping_ratio << ")";
  else if (!std::isfinite(skin) || skin < 0.0)
    s << "dem: skin must be finite and >= 0 m (0 = automatic) (got " << skin << ")";
  else if (!strain_rate.allFinite())
    s << "dem: strain rate must be finite (got " << strain_rate.transpose() << " 1/s)";
  else if (output_every < 0)
    s << "dem: output interval must be >= 0 steps (got " << output_every << ")";
  else if (!std::isfinite(servo.pressure) || servo.pressure < 0.0)
    s << "dem: servo target pressure must be > 0 Pa (compressive stress is positive; 0 = off) (got "
      << servo.pressure << " Pa)";
  else if (!servo.stress.allFinite() || (servo.stress.array() < 0.0).any())
    s << "dem: servo target stresses must be > 0 Pa (compressive stress is positive; 0 = axis not held) (got "
      << servo.stress.transpose() << " Pa)";
  else if (servo.pressure > 0.0 && (servo.stress.array() > 0.0).any())
    s << "dem: give the servo either a target pressure or target stresses, not both";
  else if (servo.Active() && (!std::isfinite(servo.max_rate) || !(servo.max_rate > 0.0)))
    s << "dem: the servo needs a maximum strain rate > 0 1/s (got " << servo.max_rate << ")";
  else if (!std::isfinite(servo.gain) || servo.gain < 0.0)
    s << "dem: servo gain must be finite and >= 0 1/s (0 = 10 x the maximum rate) (got " << servo.gain << ")";
  else if (servo.pressure > 0.0 && !strain_rate.isZero(0.0))
    s << "dem: a pressure servo sets all three strain rates: give no strain rate with it";
  else if (((servo.stress.array() > 0.0) && (strain_rate.array() != 0.0)).any())
    s << "dem: an axis held by the servo cannot also have a strain rate (got strain rate "
      << strain_rate.transpose() << " 1/s, servo stresses " << servo.stress.transpose() << " Pa)";
  else
    return true;
  if (why) *why = s.str();
  return false;
}

std::string DemSummary::BriefReport() const {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "dem: %s, %lld steps of %.4g s (%.3g dt_R), t = %.6g s, E_kin = %.6g J, E_el = %.6g J "
                "(tangential %.3g J), dissipated %.6g J, energy error %.3g J, %zu contacts (%zu sliding), "
                "max overlap %.3g, p = %.6g Pa, %zu neighbour builds, %.3g s",
                TerminationName(termination), static_cast<long long>(steps), time_step,
                rayleigh_time > 0.0 ? time_step / rayleigh_time : 0.0, time, kinetic,
                elastic_normal + elastic_tangential, elastic_tangential, dissipated, energy_error, contacts,
                sliding_contacts, max_overlap, pressure, neighbor_builds, wall_seconds);
  return buf;
}

namespace {

// Per-pair contact history, aligned with the Verlet list's pairs.
struct PairState {
  bool touching = false;
  bool resume = false;        // start forces taken from the stored values (first evaluation only)
  bool sliding = false;       // at the Coulomb cap in the last evaluation
  double fn = 0.0;            // total normal force F_n of the last evaluation [N]
  double fd = 0.0;            // its damping part F_n - F_ne [N]
  Vec3 h = Vec3::Zero();      // elastic tangential force (spring history) [N]
  Vec3 ft = Vec3::Zero();     // total tangential force of the last evaluation [N]
  double kt = 0.0;            // k_t of the last evaluation [N/m]
  Vec3 d = Vec3::Zero();      // branch x_i - x_j(image) of the last evaluation [m]
  // Non-conservative part of the last evaluation for the dissipation ledger: force on i
  // (normal damping + tangential) [N] and the torques it exerts on i and j [N m].
  Vec3 g = Vec3::Zero(), ti = Vec3::Zero(), tj = Vec3::Zero();
};

struct Ledger {
  double kinetic = 0.0, elastic_normal = 0.0, elastic_tangential = 0.0;
  double dissipated = 0.0, stiffness_change = 0.0, box_work = 0.0;
  double max_overlap = 0.0, max_ratio = 0.0;
  std::size_t contacts = 0, sliding = 0;
  Mat3 virial = Mat3::Zero();
  Mat3 elastic_virial = Mat3::Zero();  // of the elastic normal forces only (box work)
};

// Per-pair constants of the Verlet list's pairs (functions of the radii and masses only,
// computed with exactly the operations the per-step evaluation used, so the bits are unchanged).
struct PairConst {
  double radsum = 0.0;  // R_i + R_j
  double rstar = 0.0;   // R*
  double c43 = 0.0;     // (4/3) E* sqrt(R*)   (Hertz force prefactor)
  double c815 = 0.0;    // (8/15) E* sqrt(R*)  (Hertz energy prefactor)
  double c2 = 0.0;      // 2 E* sqrt(R*)       (normal stiffness prefactor)
  double cm = 0.0;      // damping: m* (logarithmic) or m* (4/3) E* (Tsuji)
};

// Minimum image of one orthorhombic component d (|d| < 1.5 L): the same value as
// d - L nearbyint(d / L) except for |d| within rounding of L/2 (never a contact: the list
// refuses boxes shorter than 2 (2 R_max + skin)). Returns false if d is further out.
inline bool FastImage(double& d, double L, double half) {
  if (d > half) d -= L;
  else if (d < -half) d += L;
  return !(std::fabs(d) > half);
}

// A fixed team of threads: Run(fn) calls fn(t) for t = 0..size()-1, t = 0 on the caller,
// and returns when all are done. Workers wait by spinning with yield (the phases are short).
class Team {
 public:
  explicit Team(int threads) : size_(threads < 1 ? 1 : std::size_t(threads)) {
    for (std::size_t t = 1; t < size_; ++t) workers_.emplace_back([this, t] { Work(t); });
  }
  ~Team() {
    stop_.store(true);
    gen_.fetch_add(1);
    for (std::thread& w : workers_) w.join();
  }
  Team(const Team&) = delete;
  Team& operator=(const Team&) = delete;
  std::size_t size() const { return size_; }
  void Run(const std::function<void(std::size_t)>& fn) {
    fn_ = &fn;
    done_.store(0);
    gen_.fetch_add(1);  // release the workers
    fn(0);
    while (done_.load() != size_ - 1) std::this_thread::yield();
  }

 private:
  void Work(std::size_t t) {
    std::uint64_t seen = 0;
    for (;;) {
      std::uint64_t g;
      while ((g = gen_.load()) == seen) std::this_thread::yield();
      seen = g;
      if (stop_.load()) return;
      (*fn_)(t);
      done_.fetch_add(1);
    }
  }
  std::size_t size_;
  std::vector<std::thread> workers_;
  const std::function<void(std::size_t)>* fn_ = nullptr;
  std::atomic<std::uint64_t> gen_{0};
  std::atomic<std::size_t> done_{0};
  std::atomic<bool> stop_{false};
};

class Engine {
 public:
  Engine(const DemOptions& o, const Material& mat, State& st)
      : o_(o), mat_(mat), st_(st), box_(st.packing.box), n_(st.packing.size()), team_(o.threads) {
    e_star_ = EffectiveYoungModulus(mat);
    g_star_ = EffectiveShearModulus(mat);
    mass_.resize(n_);
    inertia_.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) {
      const double r = st.packing.radius[i];
      mass_[i] = 4.0 * kPi / 3.0 * r * r * r * mat.density;
      inertia_[i] = 0.4 * mass_[i] * r * r;
    }
    if (st_.velocity.empty()) st_.velocity.assign(n_, Vec3::Zero());
    if (st_.angular_velocity.empty()) st_.angular_velocity.assign(n_, Vec3::Zero());
    if (st_.rotation.empty()) st_.rotation.assign(n_, Vec3::Zero());
    force_.assign(n_, Vec3::Zero());
    torque_.assign(n_, Vec3::Zero());
    const double e = o.restitution;
    if (e < 1.0) {
      if (o.damping == DemOptions::Damping::kTsujiLammps) {
        alpha_ = TsujiAlpha(e);
      } else {
        const double le = std::log(e);
        alpha_ = -2.0 * std::sqrt(5.0 / 6.0) * le / std::sqrt(le * le + kPi * kPi);
      }
    }
    rate_ = o.strain_rate;
    moving_ = o.servo.Active() || !o.strain_rate.isZero(0.0);
    double skin = o.skin;
    if (skin == 0.0) skin = 0.2 * st.packing.MeanRadius();
    list_ = VerletList(skin);
  }

  void Setup() {
    const double half = 0.5 * dt_;
    half_mass_.resize(n_);
    half_inertia_.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) {
      half_mass_[i] = half / mass_[i];
      half_inertia_[i] = half / inertia_[i];
    }
    list_.Build(st_.packing);
    BuildPairConsts();
    const bool resume = st_.meta.is_object() && st_.meta.contains("dem");
    hist_.assign(list_.size(), PairState{});
    // Stored contacts, sorted by (i, j).
    std::vector<Contact> stored = st_.contacts;
    for (Contact& c : stored)
      if (c.i > c.j) {
        std::swap(c.i, c.j);
        c.tangential = -c.tangential;  // history is the force on the first particle
      }
    std::sort(stored.begin(), stored.end(),
              [](const Contact& a, const Contact& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
    std::size_t k = 0;
    const auto& pairs = list_.pairs();
    for (std::size_t p = 0; p < pairs.size() && k < stored.size(); ++p) {
      const Index i = Index(pairs[p].i), j = Index(pairs[p].j);
      while (k < stored.size() && (stored[k].i < i || (stored[k].i == i && stored[k].j < j))) ++k;
      if (k < stored.size() && stored[k].i == i && stored[k].j == j) {
        PairState& h = hist_[p];
        h.touching = true;
        h.h = stored[k].tangential;
        h.fn = stored[k].normal_force;
        h.resume = resume;
      }
    }
    Forces(/*update=*/false);
    Observe();
    initial_energy_ = Kinetic() + led_.elastic_normal + led_.elastic_tangential;
    Servo();
  }

  // Stress diagonal [Pa] of the last Forces(): virial of the stored pair forces (the operations
  // of Observe(), so the same bits as DemSummary::stress) plus the kinetic part.
  Vec3 StressDiagonal() const {
    Vec3 s = Vec3::Zero();
    for (const PairState& hs : hist_) {
      if (!hs.touching) continue;
      const Vec3& d = hs.d;
      const double r = std::sqrt(d.squaredNorm());
      const Vec3 f = hs.fn * (d / r) + hs.ft;
      for (int k = 0; k < 3; ++k) s[k] += f[k] * d[k];
    }
    for (std::size_t i = 0; i < n_; ++i)
      for (int k = 0; k < 3; ++k) s[k] += mass_[i] * st_.velocity[i][k] * st_.velocity[i][k];
    return s / box_.Volume();
  }

  // The servo's strain rate for the next step from the current stress (no-op when inactive).
  void Servo() {
    const DemServo& sv = o_.servo;
    if (!sv.Active()) return;
    const Vec3 s = StressDiagonal();
    const double g = sv.Gain(), m = sv.max_rate;
    if (sv.pressure > 0.0) {
      const double p = (s[0] + s[1] + s[2]) / 3.0;
      rate_ = Vec3::Constant(std::clamp(g * (p - sv.pressure) / sv.pressure, -m, m));
      return;
    }
    for (int k = 0; k < 3; ++k)
      if (sv.stress[k] > 0.0) rate_[k] = std::clamp(g * (s[k] - sv.stress[k]) / sv.stress[k], -m, m);
  }

  void BuildPairConsts() {
    const auto& pairs = list_.pairs();
    if (team_.size() > 1) {  // per-particle pair lists in ascending pair order (CSR)
      adj_start_.assign(n_ + 1, 0);
      for (const NeighborPair& q : pairs) {
        ++adj_start_[q.i + 1];
        ++adj_start_[q.j + 1];
      }
      for (std::size_t i = 0; i < n_; ++i) adj_start_[i + 1] += adj_start_[i];
      adj_.resize(2 * pairs.size());
      std::vector<std::size_t> fill(adj_start_.begin(), adj_start_.end() - 1);
      for (std::size_t p = 0; p < pairs.size(); ++p) {
        adj_[fill[pairs[p].i]++] = 2 * p;      // i: + f
        adj_[fill[pairs[p].j]++] = 2 * p + 1;  // j: - f
      }
    }
    const std::vector<double>& R = st_.packing.radius;
    pc_.resize(pairs.size());
    const bool tsuji = o_.damping == DemOptions::Damping::kTsujiLammps;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const std::size_t i = pairs[p].i, j = pairs[p].j;
      PairConst& c = pc_[p];
      c.radsum = R[i] + R[j];
      c.rstar = EffectiveRadius(R[i], R[j]);
      const double ce = e_star_ * std::sqrt(c.rstar);  // as HertzEvaluator::Evaluate
      c.c43 = (4.0 / 3.0) * ce;
      c.c815 = (8.0 / 15.0) * ce;
      c.c2 = 2.0 * ce;
      const double meff = mass_[i] * mass_[j] / (mass_[i] + mass_[j]);
      c.cm = tsuji ? meff * (4.0 / 3.0) * e_star_ : meff;
    }
  }

  // Carry the history over to a rebuilt list (both sorted by (i, j)).
  void Rebuild() {
    const std::vector<NeighborPair> old_pairs = list_.pairs();
    std::vector<PairState> old = std::move(hist_);
    list_.Build(st_.packing);
    BuildPairConsts();
    ++builds_;
    const auto& pairs = list_.pairs();
    hist_.assign(pairs.size(), PairState{});
    std::size_t k = 0;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      while (k < old_pairs.size() && (old_pairs[k].i < pairs[p].i ||
                                      (old_pairs[k].i == pairs[p].i && old_pairs[k].j < pairs[p].j)))
        ++k;
      if (k < old_pairs.size() && old_pairs[k].i == pairs[p].i && old_pairs[k].j == pairs[p].j) hist_[p] = old[k];
    }
  }

  // Contact forces and torques (plus global damping) into force_, torque_; with update, the
  // history is advanced (rotated, incremented) and the dissipated work of this step
  // accumulated. The ledger's state functions (energies, virial, counts, max ratio) are not
  // computed here but by Observe() from the stored history when they are asked for (the same
  // operations in the same pair order: the same bits); only the running max overlap and, with
  // a strain rate, the elastic virial diagonal (box work) are kept per step.
  void Forces(bool update) {
    const bool strained = moving_;
    if (strained) led_.elastic_virial.setZero();
    if (team_.size() <= 1) {
      for (std::size_t i = 0; i < n_; ++i) {
        force_[i].setZero();
        torque_[i].setZero();
      }
      led_.max_overlap = PairRange<false>(0, list_.size(), update, strained, led_.max_overlap);
    } else {
      // Threads: pairs in fixed chunks write per-pair results; each particle then gathers its
      // pairs in ascending pair order and the ledger sums run over the pairs in order: the
      // same operations in the same order as the serial loop, so the same bits.
      const std::size_t np = list_.size(), T = team_.size();
      pair_f_.resize(np);
      pair_ti_.resize(np);
      pair_tj_.resize(np);
      pair_dis_.resize(np);
      pair_stf_.resize(np);
      pair_flag_.resize(np);
      if (strained) pair_evd_.resize(np);
      std::vector<double> mo(T, led_.max_overlap);
      team_.Run([&](std::size_t t) {
        mo[t] = PairRange<true>(np * t / T, np * (t + 1) / T, update, strained, led_.max_overlap);
      });
      team_.Run([&](std::size_t t) {
        for (std::size_t i = n_ * t / T; i < n_ * (t + 1) / T; ++i) {
          Vec3 f = Vec3::Zero(), tq = Vec3::Zero();
          for (std::size_t k = adj_start_[i]; k < adj_start_[i + 1]; ++k) {
            const std::size_t e = adj_[k], p = e >> 1;
            if (!(pair_flag_[p] & 8)) continue;
            if (e & 1) {
              f -= pair_f_[p];
              tq += pair_tj_[p];
            } else {
              f += pair_f_[p];
              tq += pair_ti_[p];
            }
          }
          force_[i] = f;
          torque_[i] = tq;
        }
      });
      double m = led_.max_overlap;
      for (double x : mo) m = std::max(m, x);
      led_.max_overlap = m;
      for (std::size_t p = 0; p < np; ++p) {
        const unsigned char fl = pair_flag_[p];
        if (fl & 2) led_.stiffness_change += pair_stf_[p];
        if (fl & 1) led_.dissipated += pair_dis_[p];
        if ((fl & 4) && strained)
          for (int k = 0; k < 3; ++k) led_.elastic_virial(k, k) += pair_evd_[p][k];
      }
    }
    const std::vector<Vec3>& v = st_.velocity;
    const std::vector<Vec3>& w = st_.angular_velocity;
    const double dt = dt_;
    if (o_.global_damping > 0.0) {
      const double g = o_.global_damping, gw = o_.spin_damping_ratio * g;
      for (std::size_t i = 0; i < n_; ++i) {
        force_[i] -= g * mass_[i] * v[i];
        torque_[i] -= gw * inertia_[i] * w[i];
        if (update) led_.dissipated += (g * mass_[i] * v[i].squaredNorm() + gw * inertia_[i] * w[i].squaredNorm()) * dt;
      }
    }
  }

  // Pairs [p0, p1): history update and forces. kGather = false: forces, torques and ledger
  // sums accumulated directly (serial); true: per-pair results for the gather. Returns the
  // running max overlap.
  template <bool kGather>
  double PairRange(std::size_t p0, std::size_t p1, bool update, bool strained, double max_overlap) {
    const auto& pairs = list_.pairs();
    const std::vector<double>& R = st_.packing.radius;
    const std::vector<Vec3>& x = st_.packing.position;
    const std::vector<Vec3>& v = st_.velocity;
    const std::vector<Vec3>& w = st_.angular_velocity;
    const double dt = dt_, mu = mat_.friction, xt = o_.tangential_damping;
    const double kt_pre = 8.0 * g_star_;
    const bool lammps_lever = o_.lever_arm == DemOptions::LeverArm::kLammps;
    const bool tsuji = o_.damping == DemOptions::Damping::kTsujiLammps;
    const Vec3 L = box_.Lengths();
    const Vec3 halfL = 0.5 * L;
    for (std::size_t p = p0; p < p1; ++p) {
      if (kGather) pair_flag_[p] = 0;
      const std::size_t i = pairs[p].i, j = pairs[p].j;
      const PairConst& pc = pc_[p];
      PairState& hs = hist_[p];
      Vec3 d = x[i] - x[j];
      if (!(FastImage(d[0], L[0], halfL[0]) & FastImage(d[1], L[1], halfL[1]) & FastImage(d[2], L[2], halfL[2])))
        d = box_.MinimumImage(x[i] - x[j]);
      const double rsq = d.squaredNorm();
      const double radsum = pc.radsum;
      if (!(rsq < radsum * radsum)) {
        // A contact that opens loses what is left in its spring.
        // (and the old force still did work in the first half of this step).
        if (hs.touching) {
          if (update && hs.kt > 0.0) {
            const double work = 0.5 * (hs.g.dot(v[i] - v[j]) + hs.ti.dot(w[i]) + hs.tj.dot(w[j])) * dt;
            const double c = -work + hs.h.squaredNorm() / (2.0 * hs.kt);
            if (kGather) {
              pair_dis_[p] = c;
              pair_flag_[p] = 1;
            } else {
              led_.dissipated += c;
            }
          }
          hs = PairState{};
        }
        continue;
      }
      const double r = std::sqrt(rsq);
      const Vec3 n = d / r;
      const double delta = radsum - r;
      // Hertz (HertzEvaluator::Evaluate, ContactRadius, TangentialStiffness with the same
      // operations; delta = 0 gives zeros there and here).
      double nforce = 0.0, a = 0.0, sd = 0.0;
      if (delta > 0.0) {
        sd = std::sqrt(delta);
        nforce = pc.c43 * delta * sd;
        a = std::sqrt(pc.rstar * delta);
      }
      const double kt = kt_pre * a;
      double cn = 0.0;
      if (alpha_ != 0.0) cn = tsuji ? alpha_ * std::sqrt(pc.cm * a) : alpha_ * std::sqrt(pc.cm * (pc.c2 * sd));
      const double ct = xt * cn;
      const Vec3 vr = v[i] - v[j];
      const double vn = vr.dot(n);
      const bool resume = hs.resume && !update;
      double fn = resume ? hs.fn : nforce - cn * vn;
      const double fcrit = mu * std::fabs(fn);
      const Vec3 wr = R[i] * w[i] + R[j] * w[j];
      const Vec3 vt = vr - vn * n - wr.cross(n);
      Vec3 h = hs.touching ? hs.h : Vec3::Zero();
      Vec3 h_old = h;  // after the frame update, before the increment
      if (update) {
        const double rsht = h.dot(n);
        if (std::fabs(rsht) > kFrameEpsilon * fcrit) {
          const double mag = h.norm();
          h -= rsht * n;
          const double prj = h.norm();
          h *= prj > 0.0 ? mag / prj : 0.0;
        }
        h_old = h;
        if (hs.touching && hs.kt > 0.0) {
          const double c = 0.5 * h.squaredNorm() * (1.0 / kt - 1.0 / hs.kt);
          if (kGather) {
            pair_stf_[p] = c;
            pair_flag_[p] |= 2;
          } else {
            led_.stiffness_change += c;
          }
        }
        h -= kt * dt * vt;
      }
      Vec3 ft = h - ct * vt;
      bool sliding = false;
      if (!resume) {
        const double fs = ft.norm();
        if (fs > fcrit) {
          sliding = true;
          if (h.squaredNorm() != 0.0) {
            ft *= fcrit / fs;
            h = ft + ct * vt;
          } else {
            ft.setZero();
          }
        }
      }
      const Vec3 g = (fn - nforce) * n + ft;
      const Vec3 tor = n.cross(ft);
      const double li = lammps_lever ? R[i] - 0.5 * delta : R[i];
      const double lj = lammps_lever ? R[j] - 0.5 * delta : R[j];
      const Vec3 ti = -li * tor, tj = -lj * tor;
      if (update) {
        // Work the non-conservative forces did on the grains over this step, exactly as velocity
        // Verlet applies them (trapezoid of the old and new forces on dx = v(t+dt/2) dt), minus
        // the change of the spring energy: what the step dissipated.
        const double work = 0.5 * (hs.g + g).dot(v[i] - v[j]) * dt + 0.5 * (hs.ti + ti).dot(w[i]) * dt +
                            0.5 * (hs.tj + tj).dot(w[j]) * dt;
        const double c = -work - (h.squaredNorm() - h_old.squaredNorm()) / (2.0 * kt);
        if (kGather) {
          pair_dis_[p] = c;
          pair_flag_[p] |= 1;
        } else {
          led_.dissipated += c;
        }
      }
      hs.touching = true;
      hs.resume = false;
      hs.sliding = sliding;
      hs.fn = fn;
      hs.h = h;
      hs.ft = ft;
      hs.kt = kt;
      hs.d = d;
      hs.g = g;
      hs.ti = ti;
      hs.tj = tj;

      const Vec3 f = fn * n + ft;
      if (kGather) {
        pair_f_[p] = f;  // torques -l tor: adding them = subtracting l tor
        pair_ti_[p] = ti;
        pair_tj_[p] = tj;
        pair_flag_[p] |= 8;
        if (strained) {
          for (int k = 0; k < 3; ++k) pair_evd_[p][k] = (nforce * n[k]) * d[k];
          pair_flag_[p] |= 4;
        }
      } else {
        force_[i] += f;
        force_[j] -= f;
        torque_[i] -= li * tor;
        torque_[j] -= lj * tor;
        if (strained)
          for (int k = 0; k < 3; ++k) led_.elastic_virial(k, k) += (nforce * n[k]) * d[k];
      }
      max_overlap = std::max(max_overlap, delta / (0.5 * radsum));
    }
    return max_overlap;
  }

  // The ledger's state functions of the last Forces() from the stored history, summed in pair
  // order over the touching pairs exactly as the force loop used to: elastic energies, virial
  // (and elastic virial), contact and sliding counts, max |F_t| / (mu |F_n|).
  void Observe() {
    led_.elastic_normal = led_.elastic_tangential = 0.0;
    led_.max_ratio = 0.0;
    led_.contacts = led_.sliding = 0;
    led_.virial.setZero();
    led_.elastic_virial.setZero();
    const double mu = mat_.friction;
    for (std::size_t p = 0; p < hist_.size(); ++p) {
      const PairState& hs = hist_[p];
      if (!hs.touching) continue;
      const PairConst& pc = pc_[p];
      const Vec3& d = hs.d;
      const double r = std::sqrt(d.squaredNorm());
      const Vec3 n = d / r;
      const double delta = pc.radsum - r;
      double nforce = 0.0, energy = 0.0;
      if (delta > 0.0) {
        const double sd = std::sqrt(delta);
        nforce = pc.c43 * delta * sd;
        energy = pc.c815 * delta * delta * sd;
      }
      const double fcrit = mu * std::fabs(hs.fn);
      const Vec3 f = hs.fn * n + hs.ft;
      led_.elastic_normal += energy;
      led_.elastic_tangential += hs.h.squaredNorm() / (2.0 * hs.kt);
      led_.virial += f * d.transpose();
      led_.elastic_virial += nforce * n * d.transpose();
      if (fcrit > 0.0) led_.max_ratio = std::max(led_.max_ratio, hs.ft.norm() / fcrit);
      ++led_.contacts;
      if (hs.sliding) ++led_.sliding;
    }
  }

  double Kinetic() const {
    double k = 0.0;
    for (std::size_t i = 0; i < n_; ++i)
      k += 0.5 * mass_[i] * st_.velocity[i].squaredNorm() + 0.5 * inertia_[i] * st_.angular_velocity[i].squaredNorm();
    return k;
  }

  // fn(i0, i1) over the grains, in fixed chunks on the team (per-grain work only).
  template <class Fn>
  void ForParticles(const Fn& fn) {
    const std::size_t T = team_.size();
    if (T <= 1) {
      fn(std::size_t(0), n_);
      return;
    }
    team_.Run([&](std::size_t t) { fn(n_ * t / T, n_ * (t + 1) / T); });
  }

  void Step() {
    std::vector<Vec3>& x = st_.packing.position;
    std::vector<Vec3>& v = st_.velocity;
    std::vector<Vec3>& w = st_.angular_velocity;
    std::vector<Vec3>& th = st_.rotation;
    const bool strained = moving_;
    Vec3 f = Vec3::Ones();
    if (strained) {
      for (int k = 0; k < 3; ++k) f[k] = std::exp(rate_[k] * dt_);
      const Vec3 L0 = box_.Lengths();
      box_ = Box::Orthorhombic(L0[0] * f[0], L0[1] * f[1], L0[2] * f[2]);
      st_.packing.box = box_;
    }
    const Vec3 L = box_.Lengths();
    const Mat3 virial_before = led_.elastic_virial;
    ForParticles([&](std::size_t i0, std::size_t i1) {
      for (std::size_t i = i0; i < i1; ++i) {
        v[i] += half_mass_[i] * force_[i];
        w[i] += half_inertia_[i] * torque_[i];
        x[i] += dt_ * v[i];
        th[i] += dt_ * w[i];
        if (strained) x[i] = x[i].cwiseProduct(f);  // affine remap (fix deform remap x)
        for (int k = 0; k < 3; ++k)
          if (x[i][k] < 0.0 || x[i][k] >= L[k]) {
            x[i][k] -= L[k] * std::floor(x[i][k] / L[k]);
            if (x[i][k] >= L[k]) x[i][k] = 0.0;
          }
      }
    });
    if (list_.NeedsRebuild(st_.packing)) Rebuild();
    Forces(/*update=*/true);
    if (strained)
      for (int k = 0; k < 3; ++k)
        led_.box_work += -std::log(f[k]) * 0.5 * (virial_before(k, k) + led_.elastic_virial(k, k));
    ForParticles([&](std::size_t i0, std::size_t i1) {
      for (std::size_t i = i0; i < i1; ++i) {
        v[i] += half_mass_[i] * force_[i];
        w[i] += half_inertia_[i] * torque_[i];
      }
    });
  }

  // State::contacts from the history.
  void WriteContacts() {
    st_.contacts.clear();
    const auto& pairs = list_.pairs();
    const Mat3& hinv = box_.h_inv();
    const std::vector<Vec3>& x = st_.packing.position;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const PairState& hs = hist_[p];
      if (!hs.touching) continue;
      Contact c;
      c.i = Index(pairs[p].i);
      c.j = Index(pairs[p].j);
      // x_j + h shift = x_i - d  ->  shift = h^-1 (x_i - d - x_j)
      const Vec3 s = hinv * (x[pairs[p].i] - hs.d - x[pairs[p].j]);
      for (int k = 0; k < 3; ++k) c.shift[k] = std::nearbyint(s[k]);
      c.normal_force = hs.fn;
      c.tangential = hs.h;
      st_.contacts.push_back(c);
    }
  }

  DemFrame Frame(std::int64_t step) {
    Observe();
    DemFrame f;
    f.step = step;
    f.time = double(step) * dt_;
    f.box = box_;
    f.position = &st_.packing.position;
    f.velocity = &st_.velocity;
    f.angular_velocity = &st_.angular_velocity;
    f.force = &force_;
    f.torque = &torque_;
    f.kinetic = Kinetic();
    f.elastic = led_.elastic_normal + led_.elastic_tangential;
    f.dissipated = led_.dissipated;
    f.max_tangential_ratio = led_.max_ratio;
    f.contacts = led_.contacts;
    f.sliding_contacts = led_.sliding;
    return f;
  }

  const DemOptions& o_;
  const Material& mat_;
  State& st_;
  Box box_;
  const std::size_t n_;
  double e_star_ = 0.0, g_star_ = 0.0, alpha_ = 0.0, dt_ = 0.0;
  Vec3 rate_ = Vec3::Zero();  // box strain rate of the next step [1/s] (strain_rate, or the servo's)
  bool moving_ = false;       // the box can move in this run (strain rate or servo)
  std::vector<double> mass_, inertia_;
  std::vector<double> half_mass_, half_inertia_;  // (dt/2)/m, (dt/2)/I
  std::vector<PairConst> pc_;                     // aligned with list_.pairs()
  Team team_;
  // Threads > 1: per-pair results (force on i, dissipation and stiffness-change terms, flags
  // 1 = dissipation, 2 = stiffness change, 4 = elastic virial diagonal, 8 = touching) and the
  // CSR pair lists (2 p for the pair's i, 2 p + 1 for its j).
  std::vector<Vec3> pair_f_, pair_ti_, pair_tj_, pair_evd_;
  std::vector<double> pair_dis_, pair_stf_;
  std::vector<unsigned char> pair_flag_;
  std::vector<std::size_t> adj_start_, adj_;
  std::vector<Vec3> force_, torque_;
  VerletList list_;
  std::vector<PairState> hist_;
  Ledger led_;
  double initial_energy_ = 0.0;
  std::size_t builds_ = 1;
};

}  // namespace

double DemTimeStep(const DemOptions& options, const Material& material, const State& state) {
  const Packing& pk = state.packing;
  const double dt_r = RayleighTime(material, pk.MinRadius());
  double dt = options.time_step;
  if (dt == 0.0) {
    dt = options.time_step_fraction * dt_r;
    double vmax = 0.0;
    for (const Vec3& v : state.velocity) vmax = std::max(vmax, v.norm());
    if (vmax > 0.0) dt = std::min(dt, HertzContactTime(material, pk.MinRadius(), pk.MinRadius(), 2.0 * vmax) / 50.0);
  } else if (dt > kDemMaxRayleighFraction * dt_r && !options.allow_unstable) {
    std::ostringstream s;
    s << "dem: time step " << dt << " s is " << dt / dt_r << " x the Rayleigh time " << dt_r
      << " s, above the stability bound " << kDemMaxRayleighFraction << " dt_R (allow_unstable / --force to run anyway)";
    throw Error(s.str());
  }
  return dt;
}

DemSummary RunDem(const DemOptions& options, const Material& material, State& state, Reporter* reporter) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (!material.IsValid(&why)) throw Error("dem: " + why);
  if (!state.IsValid(&why)) throw Error("dem: invalid state: " + why);
  if (!state.packing.box.IsOrthorhombic()) throw Error("dem: only orthorhombic boxes are supported");

  const double dt_r = RayleighTime(material, state.packing.MinRadius());
  const double dt = DemTimeStep(options, material, state);

  // Work on a copy so that an Error leaves the caller's state untouched.
  State work = state;
  Engine eng(options, material, work);
  eng.dt_ = dt;
  eng.Setup();

  DemSummary sum;
  sum.time_step = dt;
  sum.rayleigh_time = dt_r;
  sum.initial_energy = eng.initial_energy_;
  double max_overlap = eng.led_.max_overlap;
  sum.termination = Termination::kConverged;
  const std::int64_t report_every =
      options.output_every > 0 ? options.output_every : std::max<std::int64_t>(1, options.steps / 100);
  sum.strain_rate = eng.rate_;
  std::int64_t step = 0;
  while (step < options.steps) {
    const Vec3 rate = eng.rate_;
    eng.Step();
    eng.Servo();
    ++step;
    sum.strain_rate = rate;
    max_overlap = std::max(max_overlap, eng.led_.max_overlap);
    const double ke = eng.Kinetic();
    if (!std::isfinite(ke)) {
      sum.termination = Termination::kFailure;
      sum.message = "non-finite kinetic energy at step " + std::to_string(step) + " (time step too large?)";
      break;
    }
    bool stop = false;
    if (options.output_every > 0 && step % options.output_every == 0 && step < options.steps && options.on_frame)
      stop = !options.on_frame(eng.Frame(step));
    if (reporter && step % report_every == 0) {
      eng.Observe();
      Progress pr;
      pr.stage = "dem";
      pr.fraction = double(step) / double(std::max<std::int64_t>(1, options.steps));
      char buf[160];
      std::snprintf(buf, sizeof buf, "step %lld/%lld, E_kin = %.4g J, %zu contacts", static_cast<long long>(step),
                    static_cast<long long>(options.steps), ke, eng.led_.contacts);
      pr.line = buf;
      if (!reporter->OnProgress(pr)) stop = true;
    }
    if (stop) {
      sum.termination = Termination::kUserStopped;
      sum.message = "stopped at step " + std::to_string(step);
      break;
    }
  }
  if (options.on_frame && sum.termination != Termination::kUserStopped) options.on_frame(eng.Frame(step));
  if (sum.termination == Termination::kConverged) sum.message = "completed " + std::to_string(step) + " steps";

  eng.WriteContacts();
  eng.Observe();
  const Ledger& L = eng.led_;
  sum.steps = step;
  sum.time = double(step) * dt;
  sum.kinetic = eng.Kinetic();
  sum.elastic_normal = L.elastic_normal;
  sum.elastic_tangential = L.elastic_tangential;
  sum.dissipated = L.dissipated;
  sum.stiffness_change = L.stiffness_change;
  sum.box_work = L.box_work;
  sum.energy_error = sum.kinetic + sum.elastic_normal + sum.elastic_tangential + sum.dissipated -
                     sum.stiffness_change - sum.initial_energy - sum.box_work;
  sum.max_overlap = max_overlap;
  sum.contacts = L.contacts;
  sum.sliding_contacts = L.sliding;
  Mat3 kin = Mat3::Zero();
  for (std::size_t i = 0; i < work.packing.size(); ++i) kin += eng.mass_[i] * work.velocity[i] * work.velocity[i].transpose();
  const double vol = work.packing.box.Volume();
  sum.stress = (L.virial + kin) / vol;
  sum.pressure = sum.stress.trace() / 3.0;
  sum.neighbor_builds = eng.builds_;
  sum.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  nlohmann::json j;
  j["steps"] = sum.steps;
  j["time_step"] = dt;
  j["time"] = sum.time;
  j["restitution"] = options.restitution;
  j["friction"] = material.friction;
  j["termination"] = TerminationName(sum.termination);
  j["kinetic"] = sum.kinetic;
  j["pressure"] = sum.pressure;
  j["strain_rate"] = {sum.strain_rate[0], sum.strain_rate[1], sum.strain_rate[2]};
  if (!work.meta.is_object()) work.meta = nlohmann::json::object();
  work.meta["dem"] = j;
  state = std::move(work);
  return sum;
}

}  // namespace jampack
