// Cundall–Strack DEM engine (see include/jampack/dem/dem.h for the model and its conventions).
#include "jampack/dem/dem.h"

#include "jampack/contact/hertz.h"
#include "jampack/contact/mindlin.h"
#include "jampack/core/morton.h"
#include "jampack/core/error.h"
#include "jampack/core/team.h"
#include "jampack/neighbor/verlet_list.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#ifdef __SSE2__
#include <emmintrin.h>
#endif
#include <sstream>

namespace jampack {

namespace {
constexpr double kPi = 3.14159265358979323846;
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
  else if (!std::isfinite(checkpoint_seconds) || checkpoint_seconds < 0.0)
    s << "dem: checkpoint interval must be >= 0 s (0 = none) (got " << checkpoint_seconds << ")";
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

// Per-pair data of the Verlet list's pairs, in three streams: the constants (and the pair's
// particles), a byte of flags, and the contact history (only read for touching pairs).
// Pair constants are functions of the radii and masses only, computed with exactly the
// operations the per-step evaluation used to, so the bits are unchanged.
struct PairConst {
  std::uint32_t i = 0, j = 0;  // engine indices, i < j
  double radsum = 0.0;  // R_i + R_j
  double srstar = 0.0;  // sqrt(R*)
  double c43 = 0.0;     // (4/3) E* sqrt(R*)   (Hertz force prefactor)
  double c2 = 0.0;      // 2 E* sqrt(R*)       (normal stiffness prefactor)
  double cm = 0.0;      // damping: m* (logarithmic) or m* (4/3) E* (Tsuji)
};
enum : unsigned char {
  kTouching = 1,  // in contact at the last evaluation (the history below is live)
  kResume = 2,    // start forces taken from the stored values (first evaluation only)
  kSliding = 4,   // at the Coulomb cap in the last evaluation
};
struct PairHist {  // 64 bytes
  double fn = 0.0;         // total normal force F_n of the last evaluation [N]
  double ikt = 0.0;        // 1 / k_t of the last evaluation [m/N] (0 if k_t = 0)
  Vec3 h = Vec3::Zero();   // elastic tangential force (spring history) [N]
  Vec3 ft = Vec3::Zero();  // total tangential force of the last evaluation [N]
};
// What one pair evaluation adds to its two grains (and to the ledger, attributed to i).
struct PairOut {
  Vec3 f, g, ti, tj;  // force on i (total), its non-conservative part, torques on i and j
  Vec3 evd;           // elastic virial diagonal (nforce n_k d_k), with a strain rate
  Vec3 vir;           // virial diagonal (f_k d_k, f the total force on i), with the servo
  double dis, stf;    // dissipation (spring terms) and stiffness change of this pair [J]
  std::uint32_t i_, j_;  // the pair's grains
  unsigned char what; // 1 = dis, 2 = stf, 4 = evd, 8 = touching (f, g, ti, tj), 16 = vir
};

struct Ledger {
  double kinetic = 0.0, elastic_normal = 0.0, elastic_tangential = 0.0;
  double dissipated = 0.0, stiffness_change = 0.0, box_work = 0.0;
  double max_overlap = 0.0, max_ratio = 0.0;
  std::size_t contacts = 0, sliding = 0;
  Mat3 virial = Mat3::Zero();
  Mat3 elastic_virial = Mat3::Zero();  // diagonal of the elastic normal forces' virial (box work; Forces())
};

// Minimum image of one orthorhombic component d (|d| < 1.5 L): the same value as
// d - L nearbyint(d / L) except for |d| within rounding of L/2 (never a contact: the list
// refuses boxes shorter than 2 (2 R_max + skin)). Returns false if d is further out.
[[maybe_unused]] inline bool FastImage(double& d, double L, double half) {
  if (d > half) d -= L;
  else if (d < -half) d += L;
  return !(std::fabs(d) > half);
}

// The engine works on the grains in a spatial (cell, Morton) order so that the pairs of a grain
// are close in memory; RunDem permutes the state in and out (see DemOrder below).
class Engine {
 public:
  // order[k] = the caller's index of engine grain k (st is already in engine order).
  Engine(const DemOptions& o, const Material& mat, State& st, const std::vector<std::size_t>& order)
      : o_(o), mat_(mat), st_(st), order_(order), box_(st.packing.box), n_(st.packing.size()), team_(o.threads) {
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
    tc_.assign(n_, Vec3::Zero());
    tc_old_.assign(n_, Vec3::Zero());
    gnc_.assign(n_, Vec3::Zero());
    gnc_old_.assign(n_, Vec3::Zero());
    pdis_.assign(n_, 0.0);
    pstf_.assign(n_, 0.0);
    pevd_.assign(n_, Vec3::Zero());
    if (o.servo.Active()) pvir_.assign(n_, Vec3::Zero());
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
    hist_.assign(list_.size(), PairHist{});
    fl_.assign(list_.size(), 0);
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
        PairHist& h = hist_[p];
        fl_[p] = kTouching | (resume ? kResume : 0);
        h.h = stored[k].tangential;
        h.fn = stored[k].normal_force;
      }
    }
    Forces(/*update=*/false);
    Observe();
    initial_energy_ = Kinetic() + led_.elastic_normal + led_.elastic_tangential;
    Servo();
  }

  // Stress diagonal [Pa] of the last Forces(): virial of its pair forces f_k d_k (summed per
  // grain in the force loop, then over the grains in order) plus the kinetic part.
  Vec3 StressDiagonal() const {
    Vec3 s = vir_;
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

  // Pair constants, and with threads the split of the pairs into chunks (whole grains: chunk t
  // holds the pairs whose first grain is in [part_[t], part_[t+1])) and the chunk-crossing
  // pairs (second grain in a later chunk), which are evaluated first so that each grain can
  // start its sum with them: every grain then adds its pairs' terms in ascending pair order,
  // as the serial loop does.
  void BuildPairConsts() {
    const auto& pairs = list_.pairs();
    const std::vector<double>& R = st_.packing.radius;
    const std::size_t np = pairs.size();
    pc_.resize(np);
    const bool tsuji = o_.damping == DemOptions::Damping::kTsujiLammps;
    for (std::size_t p = 0; p < np; ++p) {
      const std::size_t i = pairs[p].i, j = pairs[p].j;
      PairConst& c = pc_[p];
      c.i = std::uint32_t(i);
      c.j = std::uint32_t(j);
      c.radsum = R[i] + R[j];
      c.srstar = std::sqrt(EffectiveRadius(R[i], R[j]));
      const kernel::HertzPairConstants hk = kernel::MakeHertzConstants(e_star_, c.srstar);  // as HertzEvaluator
      c.c43 = hk.c43;
      c.c2 = hk.c2;
      const double meff = mass_[i] * mass_[j] / (mass_[i] + mass_[j]);
      c.cm = tsuji ? meff * (4.0 / 3.0) * e_star_ : meff;
    }
    const std::size_t T = team_.size();
    part_.assign(T + 1, n_);
    pstart_.assign(T + 1, np);
    part_[0] = 0;
    pstart_[0] = 0;
    for (std::size_t t = 1; t < T; ++t) {
      std::size_t p = std::max(pstart_[t - 1], np * t / T);
      while (p < np && p > 0 && pc_[p].i == pc_[p - 1].i) ++p;
      pstart_[t] = p;
      part_[t] = p < np ? pc_[p].i : n_;
      if (part_[t] < part_[t - 1]) part_[t] = part_[t - 1];
    }
    bnd_.clear();
    bstart_.assign(T + 1, 0);
    if (T > 1) {
      for (std::size_t t = 0; t < T; ++t) {
        bstart_[t] = bnd_.size();
        for (std::size_t p = pstart_[t]; p < pstart_[t + 1]; ++p)
          if (pc_[p].j >= part_[t + 1]) bnd_.push_back(p);
      }
      bstart_[T] = bnd_.size();
      bout_.resize(bnd_.size());
      // Per grain, its crossing pairs (as the second grain) in ascending pair order (CSR).
      fstart_.assign(n_ + 1, 0);
      for (std::size_t p : bnd_) ++fstart_[pc_[p].j + 1];
      for (std::size_t i = 0; i < n_; ++i) fstart_[i + 1] += fstart_[i];
      fidx_.resize(bnd_.size());
      std::vector<std::size_t> fill(fstart_.begin(), fstart_.end() - 1);
      for (std::size_t k = 0; k < bnd_.size(); ++k) fidx_[fill[pc_[bnd_[k]].j]++] = k;
    }
  }

  // Carry the history over to a rebuilt list (both sorted by (i, j)).
  void Rebuild() {
    const std::vector<NeighborPair> old_pairs = list_.pairs();
    std::vector<PairHist> old = std::move(hist_);
    std::vector<unsigned char> old_fl = std::move(fl_);
    list_.Build(st_.packing);
    moved_ = 0.0;
    BuildPairConsts();
    ++builds_;
    const auto& pairs = list_.pairs();
    hist_.assign(pairs.size(), PairHist{});
    fl_.assign(pairs.size(), 0);
    std::size_t k = 0;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      while (k < old_pairs.size() && (old_pairs[k].i < pairs[p].i ||
                                      (old_pairs[k].i == pairs[p].i && old_pairs[k].j < pairs[p].j)))
        ++k;
      if (k < old_pairs.size() && old_pairs[k].i == pairs[p].i && old_pairs[k].j == pairs[p].j && old_fl[k]) {
        hist_[p] = old[k];
        fl_[p] = old_fl[k];
      }
    }
  }

  // Branch d = x_i - x_j (minimum image) of pair p at the current positions: the force loop,
  // Observe() and WriteContacts() all use this (the same bits).
  [[gnu::always_inline]] Vec3 Branch(std::size_t i, std::size_t j, const Vec3& L, const Vec3& halfL) const {
    const std::vector<Vec3>& x = st_.packing.position;
#if defined(__SSE2__) && !defined(JAMPACK_DEM_SCALAR)
    // FastImage on x and y without branches (selects, the same values), z as FastImage.
    const __m128d dxy = _mm_sub_pd(_mm_loadu_pd(x[i].data()), _mm_loadu_pd(x[j].data()));
    const __m128d vL = _mm_loadu_pd(L.data()), vh = _mm_loadu_pd(halfL.data());
    const __m128d gt = _mm_cmpgt_pd(dxy, vh);
    const __m128d lt = _mm_cmplt_pd(dxy, _mm_sub_pd(_mm_setzero_pd(), vh));
    const __m128d in = _mm_or_pd(_mm_and_pd(lt, _mm_add_pd(dxy, vL)), _mm_andnot_pd(lt, dxy));
    const __m128d r = _mm_or_pd(_mm_and_pd(gt, _mm_sub_pd(dxy, vL)), _mm_andnot_pd(gt, in));
    const __m128d out = _mm_cmpgt_pd(_mm_andnot_pd(_mm_set1_pd(-0.0), r), vh);
    Vec3 d;
    _mm_storeu_pd(d.data(), r);
    const double dz = x[i][2] - x[j][2];
    const double dz1 = dz > halfL[2] ? dz - L[2] : (dz < -halfL[2] ? dz + L[2] : dz);  // FastImage
    d[2] = dz1;
    if (!(int(!(std::fabs(dz1) > halfL[2])) & int(_mm_movemask_pd(out) == 0))) d = box_.MinimumImage(x[i] - x[j]);
#else
    Vec3 d = x[i] - x[j];
    if (!(int(FastImage(d[0], L[0], halfL[0])) & int(FastImage(d[1], L[1], halfL[1])) & int(FastImage(d[2], L[2], halfL[2]))))
      d = box_.MinimumImage(x[i] - x[j]);
#endif
    return d;
  }

  // Contact forces and torques (plus global damping) into force_, torque_; with update, the
  // history is advanced (rotated, incremented) and the dissipated work of this step
  // accumulated. The ledger's state functions (energies, virial, counts, max ratio) are not
  // computed here but by Observe() from the stored history when they are asked for; only the
  // running max overlap and, with a strain rate, the elastic virial diagonal (box work) are kept
  // per step.
  // Every grain adds its pairs' terms in ascending pair order (also with threads, see
  // BuildPairConsts) and the ledger terms are gathered per grain (attributed to the pair's first
  // grain) and summed over the grains in order: the results do not depend on the thread count.
  // The work of the non-conservative forces (normal damping, tangential force and its torques)
  // over the step, as velocity Verlet applies them (trapezoid of the old and new forces on
  // dx = v(t+dt/2) dt, dtheta = w(t+dt/2) dt), is summed per grain: 0.5 dt (G_old + G_new).v +
  // 0.5 dt (T_old + T_new).w with G, T the grain's non-conservative force and contact torque
  // (the sum over pairs of the same terms).
  void Forces(bool update) {
    const bool strained = moving_;
    const std::size_t T = team_.size();
    L_ = box_.Lengths();
    halfL_ = 0.5 * L_;
    std::vector<double> mo(T, led_.max_overlap);
    auto phase_b = [&](std::size_t t) {
      for (std::size_t i = part_[t]; i < part_[t + 1]; ++i) {
        Vec3 f = Vec3::Zero(), tq = Vec3::Zero(), g = Vec3::Zero();
        if (!fstart_.empty())
          for (std::size_t k = fstart_[i]; k < fstart_[i + 1]; ++k) {
            const PairOut& o = bout_[fidx_[k]];
            if (o.what & 8) {
              f -= o.f;
              tq += o.tj;
              g -= o.g;
            }
          }
        force_[i] = f;
        tc_[i] = tq;
        gnc_[i] = g;
        pdis_[i] = 0.0;
        pstf_[i] = 0.0;
        pevd_[i].setZero();
        if (!pvir_.empty()) pvir_[i].setZero();
      }
      double m = mo[t];
      std::size_t b = bstart_[t];
      const std::size_t b1 = bstart_[t + 1], p1 = pstart_[t + 1];
      Item items[kBlock];
      for (std::size_t p = pstart_[t]; p < p1;) {
        std::size_t cnt = 0;
        for (; p < p1 && cnt < kBlock; ++p) {
          Item& it = items[cnt];
          if (b < b1 && bnd_[b] == p) {
            it.kind = 2;
            it.out = &bout_[b++];
            ++cnt;
            continue;
          }
          cnt += Classify(p, it);
        }
        Evaluate<true>(items, cnt, update, strained, m);
      }
      mo[t] = m;
      GrainPass(part_[t], part_[t + 1], update);
    };
    if (T <= 1) {
      phase_b(0);
    } else {
      team_.Run([&](std::size_t t) {  // the crossing pairs, split evenly over the team
        double m = mo[t];
        Item items[kBlock];
        const std::size_t nb = bnd_.size(), b1 = nb * (t + 1) / T;
        for (std::size_t b = nb * t / T; b < b1;) {
          std::size_t cnt = 0;
          for (; b < b1 && cnt < kBlock; ++b) {
            bout_[b].what = 0;
            items[cnt].out = &bout_[b];
            cnt += Classify(bnd_[b], items[cnt]);
          }
          Evaluate<false>(items, cnt, update, strained, m);
        }
        mo[t] = m;
      });
      team_.Run(phase_b);
    }
    double m = led_.max_overlap;
    for (double x : mo) m = std::max(m, x);
    led_.max_overlap = m;
    if (strained) led_.elastic_virial.setZero();
    for (std::size_t i = 0; i < n_; ++i) {
      led_.dissipated += pdis_[i];
      led_.stiffness_change += pstf_[i];
    }
    if (strained)
      for (std::size_t i = 0; i < n_; ++i)
        for (int k = 0; k < 3; ++k) led_.elastic_virial(k, k) += pevd_[i][k];
    if (!pvir_.empty()) {
      vir_.setZero();
      for (std::size_t i = 0; i < n_; ++i) vir_ += pvir_[i];
    }
    std::swap(gnc_, gnc_old_);
    std::swap(tc_, tc_old_);
  }

  // A pair's terms on its first and on its second grain.
  [[gnu::always_inline]] void ApplyI(const PairOut& o) {
    const std::size_t i = o.i_;
    if (o.what & 8) {
      force_[i] += o.f;
      tc_[i] += o.ti;
      gnc_[i] += o.g;
    }
    if (o.what & 1) pdis_[i] += o.dis;
    if (o.what & 2) pstf_[i] += o.stf;
    if (o.what & 4) pevd_[i] += o.evd;
    if (o.what & 16) pvir_[i] += o.vir;
  }
  [[gnu::always_inline]] void ApplyJ(const PairOut& o) {
    if (!(o.what & 8)) return;
    const std::size_t j = o.j_;
    force_[j] -= o.f;
    tc_[j] += o.tj;
    gnc_[j] -= o.g;
  }

  // Grains [i0, i1) after their pair sums: the per-grain dissipation terms (into pdis_),
  // global damping, the final force and torque.
  void GrainPass(std::size_t i0, std::size_t i1, bool update) {
    const std::vector<Vec3>& v = st_.velocity;
    const std::vector<Vec3>& w = st_.angular_velocity;
    const double dt = dt_, gd = o_.global_damping, gw = o_.spin_damping_ratio * gd;
    for (std::size_t i = i0; i < i1; ++i) {
      Vec3 f = force_[i], tq = tc_[i];
      double dis = pdis_[i];
      if (update) dis -= 0.5 * ((gnc_old_[i] + gnc_[i]).dot(v[i]) + (tc_old_[i] + tc_[i]).dot(w[i])) * dt;
      if (gd > 0.0) {
        f -= gd * mass_[i] * v[i];
        tq -= gw * inertia_[i] * w[i];
        if (update) dis += (gd * mass_[i] * v[i].squaredNorm() + gw * inertia_[i] * w[i].squaredNorm()) * dt;
      }
      force_[i] = f;
      torque_[i] = tq;
      pdis_[i] = dis;
    }
  }

  // The pair evaluation runs in blocks of up to kBlock pairs, in stages (classify: branch and
  // distance; geometry: Hertz terms; history: velocities, spring, Coulomb cap; then the sums in
  // pair order), so that the latency chains of consecutive pairs overlap. The operations on
  // each pair are those of one straight evaluation (the same bits for any blocking).
  static constexpr std::size_t kBlock = 64;
  struct Item {
    std::size_t p;
    PairOut* out;
    Vec3 d;
    double rsq;
    unsigned char kind;  // 0 = in contact, 1 = opening (was in contact), 2 = crossing pair (bout_)
  };
  struct Geo {
    Vec3 n;
    double delta, nforce, kt, ikt, cn;
  };

  // Stage 1 for pair p: true if it needs an evaluation (in contact now or before).
  [[gnu::always_inline]] bool Classify(std::size_t p, Item& it) const {
    const PairConst& pc = pc_[p];
    it.p = p;
    it.d = Branch(pc.i, pc.j, L_, halfL_);
    it.rsq = it.d.squaredNorm();
    const bool contact = it.rsq < pc.radsum * pc.radsum;
    it.kind = contact ? 0 : 1;
    return contact | bool(fl_[p] & kTouching);
  }

  // Stages 2 and 3 for the items (kind 0 and 1): history update and their terms into *out.
  // kScatter: the terms go straight to the grains (ApplyI, ApplyJ, in item order; crossing
  // items: ApplyI of their stored terms); else into *out.
  template <bool kScatter>
  void Evaluate(Item* items, std::size_t cnt, bool update, bool strained, double& max_overlap) {
    const std::vector<double>& R = st_.packing.radius;
    const std::vector<Vec3>& v = st_.velocity;
    const std::vector<Vec3>& w = st_.angular_velocity;
    const double dt = dt_, mu = mat_.friction, xt = o_.tangential_damping;
    const double kt_pre = 8.0 * g_star_;
    const bool lammps_lever = o_.lever_arm == DemOptions::LeverArm::kLammps;
    const bool affine_t = o_.affine_tangential && moving_;
    const bool tsuji = o_.damping == DemOptions::Damping::kTsujiLammps;
    const bool servo = !pvir_.empty();
    Geo geo[kBlock];
    double m = max_overlap;
#if defined(__SSE2__) && !defined(JAMPACK_DEM_SCALAR)
    // Two pairs at a time (packed sqrt and division: the same correctly rounded operations).
    std::size_t ks[kBlock];
    std::size_t nk = 0;
    for (std::size_t k = 0; k < cnt; ++k) {
      ks[nk] = k;
      nk += items[k].kind == 0;
    }
    const __m128d zero = _mm_setzero_pd(), one = _mm_set1_pd(1.0), vkt = _mm_set1_pd(kt_pre);
    const __m128d valpha = _mm_set1_pd(alpha_), vhalf = _mm_set1_pd(0.5);
    for (std::size_t q = 0; q < nk; q += 2) {
      const std::size_t k0 = ks[q], k1 = ks[q + 1 < nk ? q + 1 : q];
      const Item &ia = items[k0], &ib = items[k1];
      const PairConst &pa = pc_[ia.p], &pb = pc_[ib.p];
      const __m128d r = _mm_sqrt_pd(_mm_set_pd(ib.rsq, ia.rsq));
      alignas(16) double ir[2], out[2];
      _mm_store_pd(ir, _mm_div_pd(one, r));
      geo[k0].n = ia.d * ir[0];
      geo[k1].n = ib.d * ir[1];
      const __m128d radsum = _mm_set_pd(pb.radsum, pa.radsum);
      const __m128d delta = _mm_sub_pd(radsum, r);
      // Hertz (HertzEvaluator::Evaluate, ContactRadius, TangentialStiffness; a = sqrt(R* delta)
      // as sqrt(R*) sqrt(delta); delta <= 0 gives zeros there and here).
      const __m128d pos = _mm_cmpgt_pd(delta, zero);
      const __m128d sd = _mm_sqrt_pd(_mm_and_pd(delta, pos));
      const __m128d nforce = _mm_and_pd(kernel::HertzForce(_mm_set_pd(pb.c43, pa.c43), delta, sd), pos);
      const __m128d a = kernel::HertzContactRadius(_mm_set_pd(pb.srstar, pa.srstar), sd);
      const __m128d kt = kernel::MindlinStiffness(vkt, a);
      const __m128d ikt = _mm_and_pd(_mm_div_pd(one, kt), _mm_cmpgt_pd(kt, zero));
      __m128d cn = zero;
      if (alpha_ != 0.0) {
        const __m128d cm = _mm_set_pd(pb.cm, pa.cm);
        cn = _mm_mul_pd(valpha, _mm_sqrt_pd(tsuji ? _mm_mul_pd(cm, a)
                                                  : _mm_mul_pd(cm, _mm_mul_pd(_mm_set_pd(pb.c2, pa.c2), sd))));
      }
      const __m128d ov = _mm_div_pd(delta, _mm_mul_pd(vhalf, radsum));
      auto split = [&](__m128d v, double Geo::*field) {  // lane 0 to pair k0, lane 1 to k1
        _mm_store_pd(out, v);
        geo[k0].*field = out[0];
        geo[k1].*field = out[1];
      };
      split(delta, &Geo::delta);
      split(nforce, &Geo::nforce);
      split(kt, &Geo::kt);
      split(ikt, &Geo::ikt);
      split(cn, &Geo::cn);
      _mm_store_pd(out, ov);
      m = std::max(m, out[0]);
      m = std::max(m, out[1]);
    }
#else
    for (std::size_t k = 0; k < cnt; ++k) {
      const Item& it = items[k];
      if (it.kind != 0) continue;
      const PairConst& pc = pc_[it.p];
      Geo& g = geo[k];
      const double r = std::sqrt(it.rsq);
      g.n = it.d * (1.0 / r);
      g.delta = pc.radsum - r;
      // Hertz (HertzEvaluator::Evaluate, ContactRadius, TangentialStiffness; a = sqrt(R* delta)
      // as sqrt(R*) sqrt(delta); delta = 0 gives zeros there and here).
      double nforce = 0.0, a = 0.0, sd = 0.0;
      if (g.delta > 0.0) {
        sd = std::sqrt(g.delta);
        nforce = kernel::HertzForce(pc.c43, g.delta, sd);
        a = kernel::HertzContactRadius(pc.srstar, sd);
      }
      g.nforce = nforce;
      g.kt = kernel::MindlinStiffness(kt_pre, a);
      g.ikt = g.kt > 0.0 ? 1.0 / g.kt : 0.0;
      double cn = 0.0;
      if (alpha_ != 0.0) cn = tsuji ? alpha_ * std::sqrt(pc.cm * a) : alpha_ * std::sqrt(pc.cm * (pc.c2 * sd));
      g.cn = cn;
      m = std::max(m, g.delta / (0.5 * pc.radsum));
    }
#endif
    max_overlap = m;
    for (std::size_t k = 0; k < cnt; ++k) {
      const Item& it = items[k];
      if (it.kind == 2) {
        if (kScatter) ApplyI(*it.out);
        continue;
      }
      const std::size_t p = it.p;
      const PairConst& pc = pc_[p];
      const std::size_t i = pc.i, j = pc.j;
      // Only the fields that `what` flags are read (ApplyI/ApplyJ); the three that gcc cannot
      // follow through the flags (-Wmaybe-uninitialized) start at zero.
      PairOut local;
      local.dis = local.stf = 0.0;
      local.evd.setZero();
      PairOut& o = kScatter ? local : *it.out;
      o.i_ = pc.i;
      o.j_ = pc.j;
      unsigned char& fl = fl_[p];
      PairHist& hs = hist_[p];
      if (it.kind == 1) {
        // A contact that opens loses what is left in its spring (the old force's work in the
        // first half of this step is in the per-grain trapezoid).
        o.what = 0;
        if (update && hs.ikt > 0.0) {
          o.dis = 0.5 * hs.h.squaredNorm() * hs.ikt;
          o.what = 1;
        }
        hs = PairHist{};
        fl = 0;
        if (kScatter) ApplyI(o);
        continue;
      }
      const Geo& g = geo[k];
      const Vec3& n = g.n;
      const double kt = g.kt, ikt = g.ikt;
      const bool touching = fl & kTouching;
      const double ct = xt * g.cn;
      const Vec3 vr = v[i] - v[j];
      const double vn = vr.dot(n);
      const bool resume = (fl & kResume) && !update;
      double fn = resume ? hs.fn : g.nforce - g.cn * vn;
      const double fcrit = mu * std::fabs(fn);
      const Vec3 wr = R[i] * w[i] + R[j] * w[j];
      // affine_tangential: the box's affine flow, rate (.) d, is part of the relative motion
      // at the contact (loads the spring, is damped), as in the quasi-static stage.
      const Vec3 vt = kernel::TangentialPart(affine_t ? Vec3(vr + rate_.cwiseProduct(it.d)) : vr, n, wr);
      Vec3 h = touching ? hs.h : Vec3::Zero();
      Vec3 h_old = h;  // after the frame update, before the increment
      o.what = 8;
      if (update) {
        kernel::RotateIntoTangentPlane(h, n, kernel::kFrameEpsilon * fcrit);
        h_old = h;
        if (touching && hs.ikt > 0.0) {
          o.stf = 0.5 * h.squaredNorm() * (ikt - hs.ikt);
          o.what |= 2;
        }
        h -= kt * dt * vt;
      }
      Vec3 ft = h - ct * vt;
      const bool sliding = !resume && kernel::CoulombCap(ft, h, ct, vt, fcrit);
      const Vec3 tor = n.cross(ft);
      const double li = lammps_lever ? R[i] - 0.5 * g.delta : R[i];
      const double lj = lammps_lever ? R[j] - 0.5 * g.delta : R[j];
      if (update) {
        // The change of the spring energy (the work is in the per-grain trapezoid).
        o.dis = -0.5 * (h.squaredNorm() - h_old.squaredNorm()) * ikt;
        o.what |= 1;
      }
      fl = kTouching | (sliding ? kSliding : 0);
      hs.fn = fn;
      hs.h = h;
      hs.ft = ft;
      hs.ikt = ikt;
      o.f = fn * n + ft;
      o.g = (fn - g.nforce) * n + ft;
      o.ti = -li * tor;  // torques -l tor: adding them = subtracting l tor
      o.tj = -lj * tor;
      if (strained) {
        for (int c = 0; c < 3; ++c) o.evd[c] = (g.nforce * n[c] + (affine_t ? h[c] : 0.0)) * it.d[c];
        o.what |= 4;
      }
      if (servo) {
        for (int c = 0; c < 3; ++c) o.vir[c] = o.f[c] * it.d[c];
        o.what |= 16;
      }
      if (kScatter) {
        ApplyI(o);
        ApplyJ(o);
      }
    }
  }
  // The ledger's state functions of the last Forces() from the stored history, summed in pair
  // order over the touching pairs: elastic energies, virial, contact and sliding counts,
  // max |F_t| / (mu |F_n|). (The branch is recomputed from the positions, which have not
  // moved since the evaluation: the same bits.)
  void Observe() {
    led_.elastic_normal = led_.elastic_tangential = 0.0;
    led_.max_ratio = 0.0;
    led_.contacts = led_.sliding = 0;
    led_.virial.setZero();
    const double mu = mat_.friction;
    L_ = box_.Lengths();
    halfL_ = 0.5 * L_;
    for (std::size_t p = 0; p < hist_.size(); ++p) {
      if (!(fl_[p] & kTouching)) continue;
      const PairHist& hs = hist_[p];
      const PairConst& pc = pc_[p];
      const Vec3 d = Branch(pc.i, pc.j, L_, halfL_);
      const double r = std::sqrt(d.squaredNorm());
      const Vec3 n = d * (1.0 / r);
      const double delta = pc.radsum - r;
      double energy = 0.0;
      if (delta > 0.0) {
        const double sd = std::sqrt(delta);
        energy = kernel::HertzEnergy((8.0 / 15.0) * (e_star_ * pc.srstar), delta, sd);
      }
      const double fcrit = mu * std::fabs(hs.fn);
      const Vec3 f = hs.fn * n + hs.ft;
      led_.elastic_normal += energy;
      led_.elastic_tangential += 0.5 * hs.h.squaredNorm() * hs.ikt;
      led_.virial += f * d.transpose();
      if (fcrit > 0.0) led_.max_ratio = std::max(led_.max_ratio, hs.ft.norm() / fcrit);
      ++led_.contacts;
      if (fl_[p] & kSliding) ++led_.sliding;
    }
  }

  double Kinetic() const {
    double k = 0.0;
    for (std::size_t i = 0; i < n_; ++i)
      k += 0.5 * mass_[i] * st_.velocity[i].squaredNorm() + 0.5 * inertia_[i] * st_.angular_velocity[i].squaredNorm();
    return k;
  }

  // fn(i0, i1, t) over the grains, in fixed chunks t on the team (per-grain work only).
  template <class Fn>
  void ForParticles(const Fn& fn) {
    const std::size_t T = team_.size();
    if (T <= 1) {
      fn(std::size_t(0), n_, std::size_t(0));
      return;
    }
    team_.Run([&](std::size_t t) { fn(n_ * t / T, n_ * (t + 1) / T, t); });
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
    std::vector<double> vmax2(team_.size(), 0.0);
    ForParticles([&](std::size_t i0, std::size_t i1, std::size_t t) {
      double vm = 0.0;
      for (std::size_t i = i0; i < i1; ++i) {
        v[i] += half_mass_[i] * force_[i];
        w[i] += half_inertia_[i] * torque_[i];
        vm = std::max(vm, v[i].squaredNorm());
        x[i] += dt_ * v[i];
        th[i] += dt_ * w[i];
        if (strained) x[i] = x[i].cwiseProduct(f);  // affine remap (fix deform remap x)
        for (int k = 0; k < 3; ++k)
          if (x[i][k] < 0.0 || x[i][k] >= L[k]) {
            x[i][k] -= L[k] * std::floor(x[i][k] / L[k]);
            if (x[i][k] >= L[k]) x[i][k] = 0.0;
          }
      }
      vmax2[t] = vm;
    });
    // A bound on every grain's displacement since the list was built (sum of max |v| dt, plus
    // rounding); while it is below skin/2 the list's own check cannot ask for a rebuild and is
    // skipped (so the builds happen at the same steps). A strained step voids the bound.
    double vm = 0.0;
    for (double x2 : vmax2) vm = std::max(vm, x2);
    moved_ = strained ? HUGE_VAL : moved_ + std::sqrt(vm) * dt_ + 4e-16 * L.maxCoeff();
    if (!(moved_ < 0.5 * list_.skin() * (1.0 - 1e-6)) && list_.NeedsRebuildAffine(st_.packing))
      Rebuild();  // (a strained box need not rebuild)
    Forces(/*update=*/true);
    if (strained)
      for (int k = 0; k < 3; ++k)
        led_.box_work += -std::log(f[k]) * 0.5 * (virial_before(k, k) + led_.elastic_virial(k, k));
    const std::size_t T = team_.size();
    std::vector<double> ke(T, 0.0);  // (per chunk: only its finiteness is used)
    ForParticles([&](std::size_t i0, std::size_t i1, std::size_t t) {
      double k = 0.0;
      for (std::size_t i = i0; i < i1; ++i) {
        v[i] += half_mass_[i] * force_[i];
        w[i] += half_inertia_[i] * torque_[i];
        k += mass_[i] * v[i].squaredNorm() + inertia_[i] * w[i].squaredNorm();
      }
      ke[t] = k;
    });
    double k = 0.0;
    for (double x : ke) k += 0.5 * x;
    finite_ = std::isfinite(k);
  }

  // State::contacts from the history (engine indices).
  void WriteContacts() {
    st_.contacts.clear();
    const Mat3& hinv = box_.h_inv();
    const std::vector<Vec3>& x = st_.packing.position;
    L_ = box_.Lengths();
    halfL_ = 0.5 * L_;
    for (std::size_t p = 0; p < pc_.size(); ++p) {
      if (!(fl_[p] & kTouching)) continue;
      const PairHist& hs = hist_[p];
      const PairConst& pc = pc_[p];
      Contact c;
      c.i = Index(pc.i);
      c.j = Index(pc.j);
      // x_j + h shift = x_i - d  ->  shift = h^-1 (x_i - d - x_j)
      const Vec3 s = hinv * (x[pc.i] - Branch(pc.i, pc.j, L_, halfL_) - x[pc.j]);
      for (int k = 0; k < 3; ++k) c.shift[k] = std::nearbyint(s[k]);
      c.normal_force = hs.fn;
      c.tangential = hs.h;
      st_.contacts.push_back(c);
    }
  }

  // A frame, with the per-grain arrays in the caller's order (copies).
  DemFrame Frame(std::int64_t step) {
    Observe();
    auto unpermute = [&](const std::vector<Vec3>& a, std::vector<Vec3>& out) {
      out.resize(n_);
      for (std::size_t k = 0; k < n_; ++k) out[order_[k]] = a[k];
    };
    unpermute(st_.packing.position, fr_x_);
    unpermute(st_.velocity, fr_v_);
    unpermute(st_.angular_velocity, fr_w_);
    unpermute(force_, fr_f_);
    unpermute(torque_, fr_t_);
    DemFrame f;
    f.step = step;
    f.time = double(step) * dt_;
    f.box = box_;
    f.position = &fr_x_;
    f.velocity = &fr_v_;
    f.angular_velocity = &fr_w_;
    f.force = &fr_f_;
    f.torque = &fr_t_;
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
  const std::vector<std::size_t>& order_;  // engine grain k = caller's grain order_[k]
  Box box_;
  const std::size_t n_;
  double e_star_ = 0.0, g_star_ = 0.0, alpha_ = 0.0, dt_ = 0.0;
  Vec3 L_ = Vec3::Zero(), halfL_ = Vec3::Zero();  // box lengths of the current evaluation
  Vec3 rate_ = Vec3::Zero();  // box strain rate of the next step [1/s] (strain_rate, or the servo's)
  bool moving_ = false;       // the box can move in this run (strain rate or servo)
  std::vector<double> mass_, inertia_;
  std::vector<double> half_mass_, half_inertia_;  // (dt/2)/m, (dt/2)/I
  std::vector<PairConst> pc_;                     // aligned with list_.pairs()
  std::vector<unsigned char> fl_;                 // flags (kTouching, ...), aligned with pc_
  std::vector<PairHist> hist_;                    // history, aligned with pc_ (live if kTouching)
  Team team_;
  // The chunks of the pair loop (threads): grains [part_[t], part_[t+1]) own the pairs
  // [pstart_[t], pstart_[t+1]); bnd_ the chunk-crossing pairs (chunk t: [bstart_[t],
  // bstart_[t+1])) and bout_ their terms; fstart_/fidx_ per grain its crossing pairs (CSR).
  std::vector<std::size_t> part_, pstart_, bnd_, bstart_, fstart_, fidx_;
  std::vector<PairOut> bout_;
  // What a step takes from the last one besides the State (a snapshot stores them, a resumed run
  // restores them): per grain force [N], torque [N m], and the contact torque and non-conservative
  // force of the last evaluation (in the *_old_ arrays after Forces()'s swap).
  std::array<std::pair<const char*, std::vector<Vec3>*>, 4> CarriedArrays() {
    return {{{"force", &force_}, {"torque", &torque_}, {"contact_torque", &tc_old_}, {"nonconservative_force", &gnc_old_}}};
  }
  // Per grain: force and torque (final), contact torque and non-conservative force of this and
  // of the last evaluation, and the ledger terms of this evaluation.
  std::vector<Vec3> force_, torque_, tc_, tc_old_, gnc_, gnc_old_, pevd_;
  std::vector<Vec3> pvir_;  // with the servo: per grain, its pairs' virial diagonal (as first grain)
  Vec3 vir_ = Vec3::Zero();  // their sum over the grains in order (the last Forces())
  std::vector<double> pdis_, pstf_;
  std::vector<Vec3> fr_x_, fr_v_, fr_w_, fr_f_, fr_t_;  // frame copies (caller's order)
  VerletList list_;
  Ledger led_;
  double initial_energy_ = 0.0;
  bool finite_ = true;  // kinetic energy finite after the last step
  double moved_ = 0.0;  // bound on the displacements since the last list build [m]
  std::size_t builds_ = 1;
};

// The engine's grain order: grains sorted by the Morton (Z-order) index of their cell on a grid
// of cells about one mean diameter wide (ties by index). order[k] = the caller's index of
// engine grain k. A run that resumes from RunDem's output (meta["dem"]["order"]) reuses the
// stored order, so that every grain sums its pair forces in the same order as in the
// uninterrupted run (bit for bit).
std::vector<std::size_t> SpatialOrder(const Packing& pk) {
  const std::size_t n = pk.size();
  const Vec3 L = pk.box.Lengths();
  const double cell = 2.0 * pk.MeanRadius();
  std::uint64_t m[3];
  for (int k = 0; k < 3; ++k) {
    const double c = cell > 0.0 ? std::floor(L[k] / cell) : 1.0;
    m[k] = std::uint64_t(std::min(std::max(c, 1.0), double(1u << 20)));
  }
  std::vector<std::pair<std::uint64_t, std::size_t>> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t c[3];
    for (int k = 0; k < 3; ++k) {
      double s = pk.position[i][k] / L[k];
      s -= std::floor(s);
      c[k] = std::min<std::uint64_t>(m[k] - 1, std::uint64_t(s * double(m[k])));
    }
    key[i] = {MortonSpread3(c[0]) | MortonSpread3(c[1]) << 1 | MortonSpread3(c[2]) << 2, i};
  }
  std::sort(key.begin(), key.end());
  std::vector<std::size_t> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = key[k].second;
  return order;
}

// The stored order of a resumed state if it is a permutation of its grains, else empty.
std::vector<std::size_t> StoredOrder(const State& st) {
  const std::size_t n = st.packing.size();
  if (!st.meta.is_object() || !st.meta.contains("dem")) return {};
  const nlohmann::json& d = st.meta["dem"];
  if (!d.is_object() || !d.contains("order") || !d["order"].is_array() || d["order"].size() != n) return {};
  std::vector<std::size_t> order(n);
  std::vector<char> seen(n, 0);
  for (std::size_t k = 0; k < n; ++k) {
    const nlohmann::json& e = d["order"][k];
    if (!e.is_number_integer()) return {};
    const long long v = e.get<long long>();
    if (v < 0 || std::size_t(v) >= n || seen[std::size_t(v)]) return {};
    seen[std::size_t(v)] = 1;
    order[k] = std::size_t(v);
  }
  return order;
}

// st (caller's order) -> engine order: engine grain k = st's grain order[k].
void PermuteIn(State& st, const std::vector<std::size_t>& order) {
  const std::size_t n = order.size();
  std::vector<std::size_t> inv(n);
  for (std::size_t k = 0; k < n; ++k) inv[order[k]] = k;
  auto perm = [&](auto& a) {
    if (a.size() != n) return;
    auto b = a;
    for (std::size_t k = 0; k < n; ++k) b[k] = a[order[k]];
    a = std::move(b);
  };
  perm(st.packing.position);
  perm(st.packing.radius);
  perm(st.velocity);
  perm(st.angular_velocity);
  perm(st.rotation);
  for (Contact& c : st.contacts) {  // (Setup orients and sorts them)
    c.i = Index(inv[std::size_t(c.i)]);
    c.j = Index(inv[std::size_t(c.j)]);
  }
}

// Engine order -> the caller's order; contacts with i < j (the history is the force on the
// first grain, the shift the image of the second) sorted by (i, j).
void PermuteOut(State& st, const std::vector<std::size_t>& order) {
  const std::size_t n = order.size();
  auto perm = [&](auto& a) {
    if (a.size() != n) return;
    auto b = a;
    for (std::size_t k = 0; k < n; ++k) b[order[k]] = a[k];
    a = std::move(b);
  };
  perm(st.packing.position);
  perm(st.packing.radius);
  perm(st.velocity);
  perm(st.angular_velocity);
  perm(st.rotation);
  for (Contact& c : st.contacts) {
    c.i = Index(order[std::size_t(c.i)]);
    c.j = Index(order[std::size_t(c.j)]);
    if (c.i > c.j) {
      std::swap(c.i, c.j);
      c.shift = -c.shift;
      c.tangential = -c.tangential;
    }
    for (int k = 0; k < 3; ++k)
      if (c.shift[k] == 0.0) c.shift[k] = 0.0;  // no -0
  }
  std::sort(st.contacts.begin(), st.contacts.end(),
            [](const Contact& a, const Contact& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
}

}  // namespace

// A run ends as a failure when its final energy exceeds this multiple of the initial energy plus
// the work done on it (or when the energy ledger is off by half of everything in it).
constexpr double kDemBlowUpFactor = 1e3;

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
  // A resumed run continues with the snapshot's step, time step and energy ledger.
  nlohmann::json resume;
  if (options.resume) {
    if (!state.meta.is_object() || !state.meta.contains("dem") || !state.meta["dem"].is_object() ||
        !state.meta["dem"].contains("resume"))
      throw Error("dem: resume: the state is not a snapshot of a DEM run (no meta.dem.resume)");
    resume = state.meta["dem"]["resume"];
    for (const char* k : {"step", "steps", "time_step", "initial_energy", "dissipated", "stiffness_change", "box_work",
                          "max_overlap", "neighbor_builds"})
      if (!resume.is_object() || !resume.contains(k) || !resume[k].is_number())
        throw Error(std::string("dem: resume: the snapshot's meta.dem.resume has no number '") + k + "'");
    if (resume["steps"].get<std::int64_t>() != options.steps)
      throw Error("dem: resume: the snapshot is of a run of " + std::to_string(resume["steps"].get<std::int64_t>()) +
                  " steps, not " + std::to_string(options.steps));
    const std::int64_t done = resume["step"].get<std::int64_t>();
    const double rdt = resume["time_step"].get<double>();
    if (done < 0 || done > options.steps) throw Error("dem: resume: the snapshot's step is out of range");
    if (!(rdt > 0.0) || !std::isfinite(rdt) || (rdt > kDemMaxRayleighFraction * dt_r && !options.allow_unstable))
      throw Error("dem: resume: the snapshot's time step is not valid for this state and options");
    if (StoredOrder(state).empty()) throw Error("dem: resume: the snapshot has no valid meta.dem.order");
  }
  const double dt = options.resume ? resume["time_step"].get<double>() : DemTimeStep(options, material, state);

  // Work on a copy so that an Error leaves the caller's state untouched.
  State work = state;
  std::vector<std::size_t> order = StoredOrder(state);
  if (order.empty()) order = SpatialOrder(state.packing);
  PermuteIn(work, order);
  Engine eng(options, material, work, order);
  eng.dt_ = dt;
  eng.Setup();

  DemSummary sum;
  sum.time_step = dt;
  sum.rayleigh_time = dt_r;
  std::int64_t step = 0;
  if (options.resume) {
    step = resume["step"].get<std::int64_t>();
    eng.initial_energy_ = resume["initial_energy"].get<double>();
    eng.led_.dissipated = resume["dissipated"].get<double>();
    eng.led_.stiffness_change = resume["stiffness_change"].get<double>();
    eng.led_.box_work = resume["box_work"].get<double>();
    eng.led_.max_overlap = std::max(eng.led_.max_overlap, resume["max_overlap"].get<double>());
    eng.builds_ += resume["neighbor_builds"].get<std::size_t>();
    // The last step's forces, torques and servo rate as they were (recomputing them from the
    // state would use the full-step velocities in the damping terms, not the half-step ones).
    const std::size_t n = work.packing.size();
    for (auto [key, a] : eng.CarriedArrays()) {
      const nlohmann::json& v = resume.contains(key) ? resume[key] : nlohmann::json();
      if (!v.is_array() || v.size() != 3 * n)
        throw Error(std::string("dem: resume: the snapshot's meta.dem.resume has no '") + key + "' of 3N numbers");
      for (std::size_t k = 0; k < n; ++k)
        for (int c = 0; c < 3; ++c) {
          const nlohmann::json& e = v[3 * order[k] + std::size_t(c)];
          if (!e.is_number()) throw Error(std::string("dem: resume: meta.dem.resume.") + key + " holds a non-number");
          (*a)[k][c] = e.get<double>();
        }
    }
    if (!resume.contains("rate") || !resume["rate"].is_array() || resume["rate"].size() != 3 ||
        !resume["rate"][0].is_number() || !resume["rate"][1].is_number() || !resume["rate"][2].is_number())
      throw Error("dem: resume: the snapshot's meta.dem.resume has no 'rate' of 3 numbers");
    for (int c = 0; c < 3; ++c) eng.rate_[c] = resume["rate"][c].get<double>();
  }
  sum.initial_energy = eng.initial_energy_;
  double max_overlap = eng.led_.max_overlap;
  // The snapshot after `step` (caller's order), for Reporter::OnCheckpoint.
  auto last_checkpoint = t0;
  auto checkpoint = [&](std::int64_t done) {
    eng.WriteContacts();
    State snap = work;
    PermuteOut(snap, order);
    if (!snap.meta.is_object()) snap.meta = nlohmann::json::object();
    nlohmann::json d = nlohmann::json::object();
    d["order"] = order;
    d["resume"] = {{"step", done},
                   {"steps", options.steps},
                   {"time_step", dt},
                   {"initial_energy", eng.initial_energy_},
                   {"dissipated", eng.led_.dissipated},
                   {"stiffness_change", eng.led_.stiffness_change},
                   {"box_work", eng.led_.box_work},
                   {"max_overlap", max_overlap},
                   {"neighbor_builds", eng.builds_}};
    const std::size_t n = work.packing.size();
    std::vector<double> f(3 * n);
    for (auto [key, a] : eng.CarriedArrays()) {  // the caller's order, x y z per grain
      for (std::size_t k = 0; k < n; ++k)
        for (int c = 0; c < 3; ++c) f[3 * order[k] + std::size_t(c)] = (*a)[k][c];
      d["resume"][key] = f;
    }
    d["resume"]["rate"] = {eng.rate_[0], eng.rate_[1], eng.rate_[2]};  // [1/s] of the next step
    snap.meta["dem"] = d;
    reporter->OnCheckpoint(snap);
  };
  sum.termination = Termination::kConverged;
  const std::int64_t report_every =
      options.output_every > 0 ? options.output_every : std::max<std::int64_t>(1, options.steps / 100);
  sum.strain_rate = eng.rate_;
  while (step < options.steps) {
    const Vec3 rate = eng.rate_;
    eng.Step();
    eng.Servo();
    ++step;
    sum.strain_rate = rate;
    max_overlap = std::max(max_overlap, eng.led_.max_overlap);
    if (!eng.finite_) {  // (kinetic energy summed by the last kick: finite iff Kinetic() is)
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
                    static_cast<long long>(options.steps), eng.Kinetic(), eng.led_.contacts);
      pr.line = buf;
      if (!reporter->OnProgress(pr)) stop = true;
    }
    if (stop) {
      sum.termination = Termination::kUserStopped;
      sum.message = "stopped at step " + std::to_string(step);
      break;
    }
    if (reporter && options.checkpoint_seconds > 0.0 && step < options.steps) {
      const auto now = std::chrono::steady_clock::now();
      if (std::chrono::duration<double>(now - last_checkpoint).count() >= options.checkpoint_seconds) {
        checkpoint(step);
        last_checkpoint = now;
      }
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
  // Blow-up: a run whose energy grew far beyond what it started with plus the work done on it
  // (an unstable time step forced with allow_unstable) is not a result, whatever the steps.
  if (sum.termination == Termination::kConverged) {
    const double final_energy = sum.kinetic + sum.elastic_normal + sum.elastic_tangential;
    const double supplied = sum.initial_energy + std::abs(sum.box_work) + std::abs(sum.stiffness_change);
    const double ledger = supplied + sum.dissipated + final_energy;
    if (!std::isfinite(final_energy) || !std::isfinite(sum.energy_error)) {
      sum.termination = Termination::kFailure;
      sum.message = "non-finite energy at the end (time step too large?)";
    } else if (final_energy > kDemBlowUpFactor * supplied || std::abs(sum.energy_error) > 0.5 * ledger) {
      char buf[320];
      std::snprintf(buf, sizeof buf,
                    "blew up: final energy %.4g J against %.4g J supplied (initial + work), energy error %.4g J "
                    "(time step %.4g s = %.3g dt_R too large?)",
                    final_energy, supplied, sum.energy_error, dt, dt / dt_r);
      sum.termination = Termination::kFailure;
      sum.message = buf;
    }
  }
  sum.max_overlap = max_overlap;
  sum.contacts = L.contacts;
  sum.sliding_contacts = L.sliding;
  Mat3 kin = Mat3::Zero();
  for (std::size_t i = 0; i < work.packing.size(); ++i) kin += eng.mass_[i] * work.velocity[i] * work.velocity[i].transpose();
  const double vol = work.packing.box.Volume();
  sum.stress = (L.virial + kin) / vol;
  sum.pressure = sum.stress.trace() / 3.0;
  sum.neighbor_builds = eng.builds_;

  PermuteOut(work, order);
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
  j["order"] = order;  // the engine's grain order (a resumed run reuses it: see SpatialOrder)
  work.meta["dem"] = j;
  work.law = ContactLaw{ContactLaw::kHertz, material};
  state = std::move(work);
  sum.wall_seconds = Since(t0);
  return sum;
}

nlohmann::json DemSummaryJson(const DemSummary& s, const State& state) {
  nlohmann::json js;
  js["termination"] = TerminationName(s.termination);
  js["message"] = s.message;
  js["steps"] = s.steps;
  js["time_step"] = s.time_step;
  js["rayleigh_time"] = s.rayleigh_time;
  js["time"] = s.time;
  js["initial_energy"] = s.initial_energy;
  js["kinetic"] = s.kinetic;
  js["elastic_normal"] = s.elastic_normal;
  js["elastic_tangential"] = s.elastic_tangential;
  js["dissipated"] = s.dissipated;
  js["stiffness_change"] = s.stiffness_change;
  js["box_work"] = s.box_work;
  js["strain_rate"] = {s.strain_rate[0], s.strain_rate[1], s.strain_rate[2]};
  js["stress_diagonal"] = {s.stress(0, 0), s.stress(1, 1), s.stress(2, 2)};
  js["phi"] = state.packing.PackingFraction();
  js["box_m"] = {state.packing.box.Lengths()[0], state.packing.box.Lengths()[1], state.packing.box.Lengths()[2]};
  js["energy_error"] = s.energy_error;
  js["max_overlap"] = s.max_overlap;
  js["contacts"] = s.contacts;
  js["sliding_contacts"] = s.sliding_contacts;
  js["pressure"] = s.pressure;
  js["neighbor_builds"] = s.neighbor_builds;
  js["wall_seconds"] = s.wall_seconds;
  js["atom_steps_per_second"] =
      s.wall_seconds > 0 ? double(state.packing.size()) * double(s.steps) / s.wall_seconds : 0.0;
  return js;
}

}  // namespace jampack
