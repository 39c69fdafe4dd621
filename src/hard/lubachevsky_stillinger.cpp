// Event-driven molecular dynamics of growing hard spheres (Lubachevsky-Stillinger).
//
// Algorithm (after Rapaport; Donev, Torquato & Stillinger 2005; Skoge et al. 2006):
//  - every particle has a bounding sphere, (1 + kShell) times its radius, centred where the
//    particle was when the sphere was made; two particles can only collide while their bounding
//    spheres overlap, so each particle keeps the (symmetric) list of those it overlaps, found on
//    a cell grid of bounding-sphere centres;
//  - every particle owns exactly one scheduled event, the earliest of leaving its bounding
//    sphere (then its sphere, cell and list are rebuilt) and its earliest predicted collision
//    with a neighbour; the runner-up collision is kept too, for stale events;
//  - the events sit in an indexed binary heap keyed by time: O(log N) per update;
//  - positions are advanced lazily (each particle stores the time of its last update);
//  - a collision event stores the partner's collision counter at prediction time; if the partner
//    has collided since, the event is stale and the particle falls back to its runner-up or
//    re-predicts (lazy invalidation, no global rebuild). Correctness: a collision of i and k at
//    time t is always predicted by whichever of the two changed trajectory or list last before t;
//  - global synchronisations (all particles advanced to one time, renumbered in cell order for
//    memory locality, lists rebuilt and everything re-predicted) happen only to rescale
//    velocities (when growth has drifted the kinetic energy by more than rescale_tolerance),
//    every 20 collisions per particle, when the spheres outgrow the cell grid, and at the end.
#include "jampack/hard/lubachevsky_stillinger.h"

#include "jampack/analysis/bond_order.h"
#include "jampack/analysis/contacts.h"
#include "jampack/analysis/fit.h"
#include "jampack/core/error.h"
#include "jampack/core/limits.h"
#include "jampack/core/rng.h"
#include "jampack/hard/collision.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace jampack {

bool HardSphereOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!std::isfinite(growth_rate) || growth_rate < 0.0 || growth_rate > limits::kMaxGrowthRate) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "growth rate must be in [0, %g] (faster growth is outside what Lubachevsky-Stillinger is valid for)",
                  limits::kMaxGrowthRate);
    return fail(buf);
  }
  if (!std::isfinite(target_phi) || target_phi < 0.0 || target_phi >= 1.0)
    return fail("target phi must be in [0, 1)");
  if (!std::isfinite(jam_pressure) || jam_pressure < 0.0 || jam_pressure > limits::kMaxJamPressure) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "jamming pressure must be in [0, %g] (higher reduced pressures are below the round-off of the gaps "
                  "and are never reached)",
                  limits::kMaxJamPressure);
    return fail(buf);
  }
  if (max_events < 0 || !(max_time >= 0.0) || !(max_wall_seconds >= 0.0))
    return fail("budgets must be >= 0");
  if (!(rescale_tolerance > 0.0 && rescale_tolerance < 1.0)) return fail("rescale tolerance must be in (0, 1)");
  if (!(window_collisions_per_particle > 0.0)) return fail("window size must be > 0");
  if (!(fit_min_pressure > 0.0 && fit_max_pressure > fit_min_pressure))
    return fail("free-volume fit range must satisfy 0 < min < max");
  if (!(contact_gap_tolerance > 0.0)) return fail("contact gap tolerance must be > 0");
  if (!(checkpoint_seconds >= 0.0)) return fail("checkpoint interval must be >= 0 [s]");
  if (!(slowdown_pressure >= 0.0) || !(slowdown_exponent > 0.0) || !(slowdown_floor > 0.0 && slowdown_floor <= 1.0))
    return fail("slow-down near jamming needs pressure >= 0, exponent > 0 and floor in (0, 1]");
  const bool stops = target_phi > 0.0 || jam_pressure > 0.0 || max_events > 0 || max_time > 0.0 ||
                     max_wall_seconds > 0.0;
  if (!stops) return fail("no stop condition: give a target phi, a jamming pressure or a budget");
  if (growth_rate == 0.0 && max_events == 0 && max_time == 0.0 && max_wall_seconds == 0.0)
    return fail("zero growth rate never reaches a phi or jamming target: give an event, time or wall budget");
  return true;
}

std::string HardSphereSummary::BriefReport() const {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "hard-sphere: %s; phi %.6f -> %.10f, Z = %.4g, phi_J(fit) = %.6f, %lld events "
                "(%.3g/s), %.2f s",
                TerminationName(termination), phi_initial, phi, reduced_pressure, phi_j_estimate,
                static_cast<long long>(events), events_per_second, wall_seconds);
  return buf;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kNone = -1, kCollision = 0, kExit = 1;  // kExit: leaves its bounding sphere

// The scheduled event of one particle, plus what is needed to replace it cheaply when it turns
// out stale: the runner-up collision (partner2) and the bounding-sphere exit (cross_*).
struct Event {
  double time = kInf;  // min(collision with partner, crossing)
  int kind = kNone;
  int partner = -1;
  std::uint32_t stamp = 0;
  double time2 = kInf;  // runner-up collision
  int partner2 = -1;
  std::uint32_t stamp2 = 0;
  double cross_time = kInf;
  int cross_kind = kNone;
};

// Min-heap of particle indices keyed by their event time, with O(log N) update of any entry.
// The keys live in the heap array itself, so a sift touches contiguous memory.
class EventHeap {
 public:
  void Build(const std::vector<Event>& ev) {
    const int n = static_cast<int>(ev.size());
    heap_.resize(n);
    pos_.resize(n);
    for (int i = 0; i < n; ++i) heap_[i] = {ev[i].time, i};
    for (int k = n / 2 - 1; k >= 0; --k) {
      const Entry e = heap_[k];  // a copy: Down overwrites heap_[k]
      Down(k, e);
    }
    for (int k = 0; k < n; ++k) pos_[heap_[k].id] = k;
  }
  int Top() const { return heap_[0].id; }
  void Update(int i, double t) {
    const int k = pos_[i];
    const Entry e{t, i};
    if (k > 0 && Less(e, heap_[(k - 1) / 2])) Up(k, e);
    else Down(k, e);
  }

 private:
  struct Entry {
    double t;
    int id;
  };
  static bool Less(const Entry& a, const Entry& b) { return a.t < b.t || (a.t == b.t && a.id < b.id); }
  void Place(int k, const Entry& e) {
    heap_[k] = e;
    pos_[e.id] = k;
  }
  void Up(int k, const Entry e) {
    while (k > 0) {
      const int p = (k - 1) / 2;
      if (!Less(e, heap_[p])) break;
      Place(k, heap_[p]);
      k = p;
    }
    Place(k, e);
  }
  void Down(int k, const Entry e) {
    const int n = static_cast<int>(heap_.size());
    for (;;) {
      int c = 2 * k + 1;
      if (c >= n) break;
      if (c + 1 < n && Less(heap_[c + 1], heap_[c])) ++c;
      if (!Less(heap_[c], e)) break;
      Place(k, heap_[c]);
      k = c;
    }
    Place(k, e);
  }
  std::vector<Entry> heap_;
  std::vector<int> pos_;
};

// Per-particle dynamic data, one cache line: position at time t, velocity, relative size.
struct alignas(64) Particle {
  double x[3];
  double t;     // time of the last position update
  double v[3];
  double a;     // radius / mean radius
};

class Simulation {
 public:
  Simulation(const HardSphereOptions& o, const State& state) : o_(o), input_(&state), gamma_(o.growth_rate) {
    const Packing& p = state.packing;
    n_ = static_cast<int>(p.size());
    const Vec3 Lsi = p.box.Lengths();
    const double vol_si = p.box.Volume();
    scale_ = std::cbrt(n_ / vol_si);  // SI -> reduced: number density 1
    mean_r_si_ = p.MeanRadius();
    for (int k = 0; k < 3; ++k) {
      L_[k] = Lsi[k] * scale_;
      halfL_[k] = 0.5 * L_[k];
    }
    p_.resize(n_);
    double sum_a3 = 0.0;
    a_max_ = 0.0;
    for (int i = 0; i < n_; ++i) {
      const double a = p.radius[i] / mean_r_si_;
      p_[i].a = a;
      p_[i].t = 0.0;
      sum_a3 += a * a * a;
      a_max_ = std::max(a_max_, a);
    }
    phi_coef_ = M_PI / 6.0 * sum_a3 / (L_[0] * L_[1] * L_[2]);
    s0_ = 2.0 * mean_r_si_ * scale_;
    count_.assign(n_, 0);
    ev_.resize(n_);
    id_.resize(n_);
    for (int i = 0; i < n_; ++i) id_[i] = i;
    for (int i = 0; i < n_; ++i) {
      const Vec3 w = p.box.Wrap(p.position[i]);
      for (int k = 0; k < 3; ++k) p_[i].x[k] = std::min(w[k] * scale_, std::nextafter(L_[k], 0.0));
    }
    Rng rng(o.seed);
    for (auto& q : p_)
      for (auto& c : q.v) c = rng.Normal();
    RescaleVelocities();
  }

  double Phi(double s) const { return phi_coef_ * s * s * s; }
  double S(double t) const { return s0_ + gamma_ * t; }
  double PhiNow() const { return Phi(S(t_)); }

  HardSphereSummary Run(Reporter* reporter) {
    HardSphereSummary sum;
    const auto wall0 = std::chrono::steady_clock::now();
    auto wall = [&] { return Since(wall0); };
    sum.phi_initial = PhiNow();
    const double window = o_.window_collisions_per_particle * n_;
    const bool has_target = o_.target_phi > 0.0;
    if (has_target && sum.phi_initial >= o_.target_phi) {
      sum.termination = Termination::kConverged;
      sum.message = "already at or above the target phi";
      return Finish(sum, wall());
    }
    double window_start_collisions = 0;
    if (resume_) {
      // The saved engine state is the one right before a global Resync() (the checkpoint is
      // taken at a global synchronisation), so continuing with the same Resync() repeats the
      // uninterrupted run bit for bit.
      Restore(*resume_, &sum, &window_start_collisions);
      BuildGrid(grid_phi_);
      Resync();
    } else {
      BuildGrid(has_target ? o_.target_phi : std::max(0.70, sum.phi_initial + 0.02));
      Resync();
      ResetWindow();
    }
    for (;;) {
      const int i = heap_.Top();
      const Event e = ev_[i];
      // Horizons: the phi target, the time budget and the cell-grid limit.
      double horizon = kInf;
      int horizon_kind = 0;  // 1 target, 2 time budget, 3 grid
      if (gamma_ > 0.0) {
        if (has_target) {
          const double st = std::cbrt(o_.target_phi / phi_coef_);
          horizon = (st - s0_) / gamma_;
          horizon_kind = 1;
        }
        const double tg = (grid_limit_s_ - s0_) / gamma_;
        if (tg < horizon) {
          horizon = tg;
          horizon_kind = 3;
        }
      }
      if (o_.max_time > 0.0 && o_.max_time - t_base_ < horizon) {
        horizon = o_.max_time - t_base_;
        horizon_kind = 2;
      }
      if (e.time > horizon) {
        Advance(horizon);
        if (horizon_kind == 3) {
          Synchronise();
          BuildGrid(Phi(S(t_)) + 0.04);
          ++sum.grid_rebuilds;
          Resync();
          continue;
        }
        sum.termination = horizon_kind == 1 ? Termination::kConverged : Termination::kTimeBudget;
        sum.message = horizon_kind == 1 ? "reached the target phi" : "reached the simulation-time budget";
        break;
      }
      if (!std::isfinite(e.time)) {
        sum.termination = Termination::kFailure;
        sum.message = "no further events (all particles at rest?)";
        break;
      }
      Advance(e.time);
      ++events_;
      if (e.kind == kCollision) {
        if (count_[e.partner] != e.stamp) {
          // Stale: the partner has collided since. The runner-up (if its partner is unchanged)
          // or else the crossing is i's next event: any partner that changed re-predicted with
          // i itself. Only a runner-up that is stale too needs a full re-prediction.
          Event& ei = ev_[i];
          if (ei.partner2 >= 0 && ei.time2 < ei.cross_time) {
            ei.time = ei.time2;
            ei.kind = kCollision;
            ei.partner = ei.partner2;
            ei.stamp = ei.stamp2;
            ei.partner2 = -2;  // unknown from here on
            heap_.Update(i, ev_[i].time);
          } else if (ei.partner2 == -1) {
            ei.time = ei.cross_time;
            ei.kind = ei.cross_kind;
            ei.partner = -1;
            heap_.Update(i, ev_[i].time);
          } else {
            Predict(i);
          }
          --events_;  // stale prediction, not a physical event
          ++stale_;
        } else {
          Collide(i, e.partner);
          ++collisions_;
        }
      } else {
        Rebuild(i);
        ++list_rebuilds_;
      }
      const bool rescale = std::abs(ke_ / ke_target_ - 1.0) > o_.rescale_tolerance;
      if (rescale || collisions_ - sorted_at_collisions_ >= kResortCollisionsPerParticle * n_) {
        // Global synchronisation: rescale velocities if needed, and restore memory locality
        // (particles stored in cell order) before re-predicting everything.
        Synchronise();
        if (rescale) {
          RescaleVelocities();
          ++rescales_;
        }
        // Checkpoints are taken only here, between a synchronisation and the Resync() that every
        // run does at this point, so a resumed run continues exactly as an uninterrupted one.
        if (reporter && o_.checkpoint_seconds > 0.0 && wall() - last_checkpoint_ >= o_.checkpoint_seconds) {
          last_checkpoint_ = wall();
          State snap = *input_;
          Snapshot(snap);
          snap.meta["checkpoint"] = {{"stage", "hard-sphere"}, {"phi", PhiNow()}, {"events", events_},
                                     {"reduced_pressure", last_pressure_}};
          snap.meta["hard_sphere_engine"] = EngineState(sum, window_start_collisions);
          reporter->OnCheckpoint(snap);
        }
        Resync();
      }
      if (o_.max_events > 0 && events_ >= o_.max_events) {
        sum.termination = Termination::kEventBudget;
        sum.message = "reached the event budget";
        break;
      }
      if (collisions_ - window_start_collisions >= window) {
        window_start_collisions = collisions_;
        const PressureSample ps = CloseWindow();
        sum.history.push_back(ps);
        const double w = wall();
        if (reporter) {
          Progress pr;
          pr.stage = "hard-sphere";
          char buf[200];
          std::snprintf(buf, sizeof buf, "phi %.8f  Z %.4g  events %lld  (%.3g ev/s)", ps.phi,
                        ps.pressure, static_cast<long long>(events_), events_ / std::max(w, 1e-9));
          pr.line = buf;
          if (has_target && o_.growth_rate > 0) pr.fraction = ps.phi / o_.target_phi;
          if (!reporter->OnProgress(pr)) {
            sum.termination = Termination::kUserStopped;
            sum.message = "stopped by the caller";
            break;
          }
        }
        const bool past_end = o_.slowdown_end_pressure > 0.0 && ps.pressure > o_.slowdown_end_pressure;
        if (o_.slowdown_pressure > 0.0 && past_end && gamma_ < o_.growth_rate) {
          // The network has formed: squeeze the remaining gaps at the full rate.
          Synchronise();
          gamma_ = o_.growth_rate;
          Resync();
        } else if (o_.slowdown_pressure > 0.0 && ps.pressure > o_.slowdown_pressure && !past_end &&
                   gamma_ > 0.0) {
          // Near jamming, slow the growth so the contact network can relax its floppy modes:
          // gamma = rate * max(floor, (P_s / Z)^kappa), changed only in steps of > 20 %.
          const double want = o_.growth_rate *
              std::max(o_.slowdown_floor, std::pow(o_.slowdown_pressure / ps.pressure, o_.slowdown_exponent));
          if (want < 0.8 * gamma_) {
            Synchronise();
            gamma_ = want;
            Resync();
          }
        }
        if (o_.jam_pressure > 0.0 && ps.pressure >= o_.jam_pressure) {
          sum.termination = Termination::kConverged;
          sum.message = "jammed: reduced pressure above the threshold";
          break;
        }
        if (o_.max_wall_seconds > 0.0 && w >= o_.max_wall_seconds) {
          sum.termination = Termination::kWallBudget;
          sum.message = "reached the wall-clock budget";
          break;
        }
      }
    }
    return Finish(sum, wall());
  }

  // Writes the configuration at the current time (SI) into `state` without disturbing the run.
  void Snapshot(State& state) const {
    const double f = 2.0 * mean_r_si_ / S(t_);  // reduced -> SI, radii kept
    state.packing.box = Box::Orthorhombic(L_[0] * f, L_[1] * f, L_[2] * f);
    for (int i = 0; i < n_; ++i) {
      const Particle& q = p_[i];
      const double dt = t_ - q.t;
      const Vec3 x(q.x[0] + q.v[0] * dt, q.x[1] + q.v[1] * dt, q.x[2] + q.v[2] * dt);
      state.packing.position[id_[i]] = state.packing.box.Wrap(x * f);
    }
    state.velocity.clear();  // thermal velocities have no SI scale; a restart draws new ones
    state.contacts.clear();
  }
  // The whole dynamic state at a global synchronisation (all particles at t = 0, in slot
  // order), with the run's counters, pressure windows and history: what Restore() needs to
  // continue bit for bit. Doubles are JSON numbers, which nlohmann writes in their shortest
  // round-trip form and reads back exactly.
  nlohmann::json EngineState(const HardSphereSummary& sum, double window_start_collisions) const {
    nlohmann::json j;
    j["format"] = kEngineFormat;
    j["n"] = n_;
    j["options"] = OptionsKey();
    std::vector<double> x(3 * std::size_t(n_)), v(3 * std::size_t(n_));
    for (int i = 0; i < n_; ++i)
      for (int k = 0; k < 3; ++k) {
        x[3 * std::size_t(i) + k] = p_[i].x[k];
        v[3 * std::size_t(i) + k] = p_[i].v[k];
      }
    j["x"] = x;
    j["v"] = v;
    j["id"] = id_;
    j["count"] = count_;
    j["L"] = {L_[0], L_[1], L_[2]};
    j["scalars"] = {scale_, mean_r_si_, phi_coef_, a_max_, s0_, t_, t_base_, gamma_, grid_phi_, ke_,
                    ke_target_, window_t0_, ke_integral_, virial_, run_virial_, run_ke_integral_,
                    run_time_, last_pressure_, window_start_collisions, sum.phi_initial};
    j["counters"] = {events_, collisions_, list_rebuilds_, rescales_, stale_, sorted_at_collisions_,
                     sum.grid_rebuilds};
    nlohmann::json h = nlohmann::json::array();
    for (const PressureSample& ps : sum.history) h.push_back({ps.time, ps.phi, ps.pressure, ps.events});
    j["history"] = h;
    return j;
  }
  void Restore(const nlohmann::json& j, HardSphereSummary* sum, double* window_start_collisions) {
    auto bad = [](const std::string& why) {
      throw Error("hard-sphere checkpoint: " + why + " (not a checkpoint of this version, or damaged)");
    };
    try {
      if (!j.is_object() || j.value("format", std::string()) != kEngineFormat) bad("unknown engine format");
      if (j.at("n").get<int>() != n_) bad("particle count differs from the state's");
      if (j.at("options") != OptionsKey())
        bad("written with other hard-sphere options (" + j.at("options").dump() + ", now " + OptionsKey().dump() + ")");
      const auto x = j.at("x").get<std::vector<double>>(), v = j.at("v").get<std::vector<double>>();
      const auto id = j.at("id").get<std::vector<int>>();
      const auto count = j.at("count").get<std::vector<std::uint32_t>>();
      const auto L = j.at("L").get<std::vector<double>>();
      const auto sc = j.at("scalars").get<std::vector<double>>();
      const auto ct = j.at("counters").get<std::vector<std::int64_t>>();
      const std::size_t n = std::size_t(n_);
      if (x.size() != 3 * n || v.size() != 3 * n || id.size() != n || count.size() != n || L.size() != 3 ||
          sc.size() != 20 || ct.size() != 7)
        bad("arrays of the wrong length");
      std::vector<char> seen(n, 0);
      for (int i : id) {
        if (i < 0 || std::size_t(i) >= n || seen[i]) bad("particle order is not a permutation");
        seen[i] = 1;
      }
      for (double d : x) if (!std::isfinite(d)) bad("non-finite position");
      for (double d : v) if (!std::isfinite(d)) bad("non-finite velocity");
      for (double d : sc) if (!std::isfinite(d)) bad("non-finite scalar");
      for (int k = 0; k < 3; ++k) {
        L_[k] = L[k];
        halfL_[k] = 0.5 * L_[k];
      }
      scale_ = sc[0], mean_r_si_ = sc[1], phi_coef_ = sc[2], a_max_ = sc[3], s0_ = sc[4], t_ = sc[5];
      t_base_ = sc[6], gamma_ = sc[7], grid_phi_ = sc[8], ke_ = sc[9], ke_target_ = sc[10];
      window_t0_ = sc[11], ke_integral_ = sc[12], virial_ = sc[13], run_virial_ = sc[14];
      run_ke_integral_ = sc[15], run_time_ = sc[16], last_pressure_ = sc[17];
      *window_start_collisions = sc[18];
      sum->phi_initial = sc[19];
      events_ = ct[0], collisions_ = ct[1], list_rebuilds_ = ct[2], rescales_ = ct[3], stale_ = ct[4];
      sorted_at_collisions_ = ct[5];
      sum->grid_rebuilds = ct[6];
      id_ = id;
      count_ = count;
      const Packing& p = input_->packing;
      for (std::size_t i = 0; i < n; ++i) {
        Particle& q = p_[i];
        for (int k = 0; k < 3; ++k) {
          q.x[k] = x[3 * i + k];
          q.v[k] = v[3 * i + k];
        }
        q.t = t_;
        q.a = p.radius[id_[i]] / mean_r_si_;
      }
      sum->history.clear();
      for (const auto& h : j.at("history")) {
        PressureSample ps;
        ps.time = h.at(0).get<double>();
        ps.phi = h.at(1).get<double>();
        ps.pressure = h.at(2).get<double>();
        ps.events = h.at(3).get<std::int64_t>();
        sum->history.push_back(ps);
      }
    } catch (const nlohmann::json::exception& e) {
      bad(std::string("malformed engine state: ") + e.what());
    }
  }
  // The options a checkpoint must have been written with (those that shape the trajectory).
  nlohmann::json OptionsKey() const {
    return {{"growth_rate", o_.growth_rate}, {"target_phi", o_.target_phi}, {"jam_pressure", o_.jam_pressure},
            {"rescale_tolerance", o_.rescale_tolerance}, {"window", o_.window_collisions_per_particle},
            {"slowdown", {o_.slowdown_pressure, o_.slowdown_exponent, o_.slowdown_floor, o_.slowdown_end_pressure}},
            {"max_time", o_.max_time}, {"seed", o_.seed}};
  }
  void ResumeFrom(const nlohmann::json* engine) { resume_ = engine; }

  // Writes the final configuration back (SI) into the state.
  void Store(State& state) {
    Synchronise();
    Snapshot(state);
  }

 private:
  // --- time bookkeeping -------------------------------------------------------------------
  void Advance(double t) {
    ke_integral_ += ke_ * (t - t_);
    t_ = t;
  }
  // All particles to the current time, then restart the clock at 0 (keeps times small).
  void Synchronise() {
    for (auto& q : p_) {
      const double dt = t_ - q.t;
      for (int k = 0; k < 3; ++k) q.x[k] += q.v[k] * dt;
      q.t = 0.0;
    }
    s0_ = S(t_);
    t_base_ += t_;
    window_t0_ -= t_;
    t_ = 0.0;
  }
  void RescaleVelocities() {
    double p[3] = {0, 0, 0};
    for (const auto& q : p_)
      for (int k = 0; k < 3; ++k) p[k] += q.v[k];
    double ke = 0.0;
    for (auto& q : p_)
      for (int k = 0; k < 3; ++k) {
        q.v[k] -= p[k] / n_;
        ke += 0.5 * q.v[k] * q.v[k];
      }
    ke_target_ = 1.5 * (n_ - 1);  // kT = 1 with the centre-of-mass motion removed
    const double f = std::sqrt(ke_target_ / ke);
    for (auto& q : p_)
      for (auto& c : q.v) c *= f;
    ke_ = ExactKineticEnergy();
    ke_target_ = ke_;
    for (auto& c : count_) ++c;  // every trajectory changed: every stored prediction is stale
  }
  double ExactKineticEnergy() const {
    double ke = 0.0;
    for (const auto& q : p_)
      for (double c : q.v) ke += 0.5 * c * c;
    return ke;
  }

  // --- pressure windows -------------------------------------------------------------------
  void ResetWindow() {
    window_t0_ = t_;
    ke_integral_ = 0.0;
    virial_ = 0.0;
  }
  PressureSample CloseWindow() {
    PressureSample ps;
    const double dt = t_ - window_t0_;
    const double kT = 2.0 * (ke_integral_ / dt) / (3.0 * (n_ - 1));
    ps.pressure = (n_ - 1.0) / n_ + virial_ / (3.0 * dt * n_ * kT);
    ps.phi = PhiNow();
    ps.time = t_base_ + t_;
    ps.events = events_;
    run_virial_ += virial_;
    run_ke_integral_ += ke_integral_;
    run_time_ += dt;
    last_pressure_ = ps.pressure;
    ResetWindow();
    return ps;
  }

  // --- cells ------------------------------------------------------------------------------
  void BuildGrid(double phi_grid) {
    grid_phi_ = phi_grid;
    // Cells at least one maximum diameter wide at phi_grid; an axis with fewer than 3 such
    // cells uses one cell and the minimum image instead. The minimum image is right while every
    // pair that can collide before a list rebuild is closer than half the box: both particles
    // stay inside their bounding spheres, so such a pair is at most
    // (1 + 2 kShell) (R_i + R_j) <= (1 + 2 kShell) a_max s apart.
    const double s_grid = std::cbrt(phi_grid / phi_coef_);
    const double dmax = a_max_ * s_grid * (1.0 + kShell);  // largest bounding-sphere diameter
    grid_limit_s_ = kInf;
    for (int k = 0; k < 3; ++k) {
      int nc = static_cast<int>(std::floor(L_[k] / dmax));
      if (nc < 3) {
        nc = 1;
        const double limit = 0.5 * L_[k] / (a_max_ * (1.0 + 2.0 * kShell));
        if (S(t_) >= limit * (1.0 - 1e-12))
          throw Error("box too small: the largest spheres with their neighbour shells span half the box; "
                      "use more particles");
        grid_limit_s_ = std::min(grid_limit_s_, limit);
      } else {
        grid_limit_s_ = std::min(grid_limit_s_, (L_[k] / nc) / (a_max_ * (1.0 + kShell)));
      }
      nc_[k] = nc;
      w_[k] = L_[k] / nc;
    }
    const std::size_t ncell = std::size_t(nc_[0]) * nc_[1] * nc_[2];
    head_.assign(ncell, -1);
    next_.assign(n_, -1);
    prev_.assign(n_, -1);
    cell_.assign(3 * n_, 0);
    for (int i = 0; i < n_; ++i) {
      for (int k = 0; k < 3; ++k) {
        double& xk = p_[i].x[k];
        if (xk >= L_[k]) xk -= L_[k];
        if (xk < 0.0) xk += L_[k];
        cell_[3 * i + k] = std::min(nc_[k] - 1, std::max(0, static_cast<int>(xk / w_[k])));
      }
      Insert(i);
    }
  }
  // Renumbers the particles in cell order so that neighbours are close in memory (the scan of
  // the 27 cells is bound by memory latency otherwise). Only between a Synchronise() and a
  // PredictAll(): events refer to particle slots. id_ maps slots back to input indices.
  void SortByCell() {
    const std::size_t ncell = head_.size();
    std::vector<int> start(ncell + 1, 0);
    for (int i = 0; i < n_; ++i) ++start[CellId(i) + 1];
    for (std::size_t c = 0; c < ncell; ++c) start[c + 1] += start[c];
    std::vector<int> slot(n_);
    for (int i = 0; i < n_; ++i) slot[i] = start[CellId(i)]++;
    std::vector<Particle> p(n_);
    std::vector<int> id(n_), cell(3 * n_);
    std::vector<std::uint32_t> count(n_);
    for (int i = 0; i < n_; ++i) {
      const int k = slot[i];
      p[k] = p_[i];
      id[k] = id_[i];
      count[k] = count_[i];
      for (int d = 0; d < 3; ++d) cell[3 * k + d] = cell_[3 * i + d];
    }
    p_.swap(p);
    id_.swap(id);
    count_.swap(count);
    cell_.swap(cell);
    head_.assign(ncell, -1);
    for (int i = n_ - 1; i >= 0; --i) Insert(i);
    sorted_at_collisions_ = collisions_;
  }
  std::size_t CellId(int i) const {
    return (std::size_t(cell_[3 * i + 2]) * nc_[1] + cell_[3 * i + 1]) * nc_[0] + cell_[3 * i];
  }
  void Insert(int i) {
    const std::size_t c = CellId(i);
    prev_[i] = -1;
    next_[i] = head_[c];
    if (head_[c] >= 0) prev_[head_[c]] = i;
    head_[c] = i;
  }
  void Remove(int i) {
    if (prev_[i] >= 0) next_[prev_[i]] = next_[i];
    else head_[CellId(i)] = next_[i];
    if (next_[i] >= 0) prev_[next_[i]] = prev_[i];
  }

  // --- prediction -------------------------------------------------------------------------
  void PredictAll() {
    for (int i = 0; i < n_; ++i) PredictNoHeap(i);
    heap_.Build(ev_);
  }
  void Predict(int i) {
    PredictNoHeap(i);
    heap_.Update(i, ev_[i].time);
  }
  // Calls f(j, sx, sy, sz) for every particle j != i whose bounding-sphere centre lies in the 27
  // (fewer on single-cell axes) cells around i's, with the periodic shift of that cell's image
  // (x_j - shift is j seen from i; single-cell axes get shift 0 and use the minimum image).
  template <class F>
  void ForNearbyCells(int i, F&& f) const {
    static const int kOrder[3] = {0, -1, 1};
    const int nz = nc_[2] == 1 ? 1 : 3, ny = nc_[1] == 1 ? 1 : 3, nx = nc_[0] == 1 ? 1 : 3;
    const int ci0 = cell_[3 * i], ci1 = cell_[3 * i + 1], ci2 = cell_[3 * i + 2];
    for (int iz = 0; iz < nz; ++iz) {
      int cz = ci2 + kOrder[iz];
      double sz = 0.0;
      if (cz < 0) { cz += nc_[2]; sz = L_[2]; } else if (cz >= nc_[2]) { cz -= nc_[2]; sz = -L_[2]; }
      for (int iy = 0; iy < ny; ++iy) {
        int cy = ci1 + kOrder[iy];
        double sy = 0.0;
        if (cy < 0) { cy += nc_[1]; sy = L_[1]; } else if (cy >= nc_[1]) { cy -= nc_[1]; sy = -L_[1]; }
        const std::size_t row = (std::size_t(cz) * nc_[1] + cy) * nc_[0];
        for (int ix = 0; ix < nx; ++ix) {
          int cx = ci0 + kOrder[ix];
          double sx = 0.0;
          if (cx < 0) { cx += nc_[0]; sx = L_[0]; } else if (cx >= nc_[0]) { cx -= nc_[0]; sx = -L_[0]; }
          for (int j = head_[row + cx]; j >= 0; j = next_[j])
            if (j != i) f(j, sx, sy, sz);
        }
      }
    }
  }
  // Minimum image of one component (|d| < 1.5 L, which holds for every pair we look at).
  double Image(double d, int k) const {
    if (d > halfL_[k]) return d - L_[k];
    if (d < -halfL_[k]) return d + L_[k];
    return d;
  }
  // Do the bounding spheres of i and j overlap? (They are then on each other's neighbour list.)
  bool BoundingOverlap(int i, int j, double sx, double sy, double sz) const {
    const Ref& a = ref_[i];
    const Ref& b = ref_[j];
    double d0 = b.x[0] - a.x[0] - sx, d1 = b.x[1] - a.x[1] - sy, d2 = b.x[2] - a.x[2] - sz;
    if (nc_[0] == 1) d0 = Image(d0, 0);
    if (nc_[1] == 1) d1 = Image(d1, 1);
    if (nc_[2] == 1) d2 = Image(d2, 2);
    const double rr = a.rb + b.rb;
    return d0 * d0 + d1 * d1 + d2 * d2 < rr * rr;
  }
  // Earliest and runner-up collisions of i (already brought to t_) with its neighbour-list
  // particles, if earlier than best.time (the exit time).
  void ScanNeighbors(int i, Event& best) const {
    const Particle& pi = p_[i];
    const double s = S(t_), g0 = 0.5 * gamma_, t = t_;
    const double H = best.time;
    double T1 = H, T2 = H;
    int p1 = -1, p2 = -1;
    for (const int j : nbr_[i]) {
      const Particle& pj = p_[j];
      const double dtj = t - pj.t;
      const double r0 = Image(pj.x[0] + pj.v[0] * dtj - pi.x[0], 0);
      const double r1 = Image(pj.x[1] + pj.v[1] * dtj - pi.x[1], 1);
      const double r2 = Image(pj.x[2] + pj.v[2] * dtj - pi.x[2], 2);
      const double aij = pi.a + pj.a;
      const double dt = hard::CollisionTime(r0, r1, r2, pj.v[0] - pi.v[0], pj.v[1] - pi.v[1],
                                            pj.v[2] - pi.v[2], 0.5 * s * aij, g0 * aij, T2);
      if (dt < T1) {
        T2 = T1;
        p2 = p1;
        T1 = dt;
        p1 = j;
      } else if (dt < T2) {
        T2 = dt;
        p2 = j;
      }
    }
    if (p1 >= 0) {
      best.time = T1;
      best.kind = kCollision;
      best.partner = p1;
      best.stamp = count_[p1];
    }
    best.partner2 = p2;
    if (p2 >= 0) {
      best.time2 = T2;
      best.stamp2 = count_[p2];
    }
  }
  // All bounding spheres anew at the current time (after a Synchronise): centred on the
  // particles, radius (1 + kShell) times the current radius, and every neighbour list.
  void BuildNeighbors() {
    const double s = S(t_);
    ref_.resize(n_);
    nbr_.resize(n_);
    for (int i = 0; i < n_; ++i) {
      for (int k = 0; k < 3; ++k) ref_[i].x[k] = p_[i].x[k];
      ref_[i].rb = 0.5 * p_[i].a * s * (1.0 + kShell);
      nbr_[i].clear();
    }
    for (int i = 0; i < n_; ++i)
      ForNearbyCells(i, [&](int j, double sx, double sy, double sz) {
        if (j > i && BoundingOverlap(i, j, sx, sy, sz)) {
          nbr_[i].push_back(j);
          nbr_[j].push_back(i);
        }
      });
  }
  // i has reached the edge of its bounding sphere: a new sphere around it, a new cell, and a new
  // neighbour list (kept symmetric). Then i re-predicts; new neighbours need not, since i's own
  // prediction covers every pair it is now in.
  void Rebuild(int i) {
    Bring(i);
    Particle& q = p_[i];
    for (const int j : nbr_[i]) {
      auto& l = nbr_[j];
      for (std::size_t k = 0; k < l.size(); ++k)
        if (l[k] == i) {
          l[k] = l.back();
          l.pop_back();
          break;
        }
    }
    nbr_[i].clear();
    Remove(i);
    for (int k = 0; k < 3; ++k) {
      if (q.x[k] >= L_[k]) q.x[k] -= L_[k];
      else if (q.x[k] < 0.0) q.x[k] += L_[k];
      cell_[3 * i + k] = std::min(nc_[k] - 1, std::max(0, static_cast<int>(q.x[k] / w_[k])));
      ref_[i].x[k] = q.x[k];
    }
    ref_[i].rb = 0.5 * q.a * S(t_) * (1.0 + kShell);
    Insert(i);
    ForNearbyCells(i, [&](int j, double sx, double sy, double sz) {
      if (BoundingOverlap(i, j, sx, sy, sz)) {
        nbr_[i].push_back(j);
        nbr_[j].push_back(i);
      }
    });
    Predict(i);
  }
  // After a Synchronise: restore memory order, rebuild bounding spheres and lists, re-predict.
  void Resync() {
    for (int i = 0; i < n_; ++i)  // positions have drifted since their spheres were made
      for (int k = 0; k < 3; ++k) {
        double& xk = p_[i].x[k];
        if (xk >= L_[k]) xk -= L_[k];
        else if (xk < 0.0) xk += L_[k];
        cell_[3 * i + k] = std::min(nc_[k] - 1, std::max(0, static_cast<int>(xk / w_[k])));
      }
    SortByCell();  // also rebuilds the cell lists from cell_
    BuildNeighbors();
    PredictAll();
  }

  void PredictNoHeap(int i) {
    Event best;
    Particle& pi = p_[i];
    // Bring i to the current time (no physical change), so every prediction starts from t_.
    const double dti = t_ - pi.t;
    for (int k = 0; k < 3; ++k) pi.x[k] += pi.v[k] * dti;
    pi.t = t_;
    // Bounding-sphere exit: a lower bound on the time at which |x - x_ref| + r(t) reaches r_b
    // (triangle inequality: the sphere moves at most |v| + dr/dt away from the edge per unit
    // time). Reaching it rebuilds i's sphere and list, whether or not i has really left.
    {
      const Ref& rf = ref_[i];
      const double d0 = pi.x[0] - rf.x[0], d1 = pi.x[1] - rf.x[1], d2 = pi.x[2] - rf.x[2];
      const double dist = std::sqrt(d0 * d0 + d1 * d1 + d2 * d2);
      const double margin = rf.rb - 0.5 * pi.a * S(t_) - dist;
      const double speed = std::sqrt(pi.v[0] * pi.v[0] + pi.v[1] * pi.v[1] + pi.v[2] * pi.v[2]) +
                           0.5 * gamma_ * pi.a;
      best.time = margin <= 0.0 ? 0.0 : (speed > 0.0 ? margin / speed : kInf);
      best.kind = kExit;
    }
    best.cross_time = best.time;
    best.cross_kind = best.kind;
    ScanNeighbors(i, best);
    best.time += t_;
    best.time2 += t_;
    best.cross_time += t_;
    ev_[i] = best;
  }

  // --- events -----------------------------------------------------------------------------
  void Bring(int i) {
    Particle& q = p_[i];
    const double dt = t_ - q.t;
    for (int k = 0; k < 3; ++k) q.x[k] += q.v[k] * dt;
    q.t = t_;
  }
  void Collide(int i, int j) {
    Bring(i);
    Bring(j);
    double r[3];
    double r2 = 0.0;
    Particle& pi = p_[i];
    Particle& pj = p_[j];
    for (int k = 0; k < 3; ++k) {
      r[k] = pj.x[k] - pi.x[k];
      if (r[k] > halfL_[k]) r[k] -= L_[k];
      else if (r[k] < -halfL_[k]) r[k] += L_[k];
      r2 += r[k] * r[k];
    }
    const double rn = std::sqrt(r2);
    double u = 0.0;
    for (int k = 0; k < 3; ++k) {
      r[k] /= rn;
      u += (pj.v[k] - pi.v[k]) * r[k];
    }
    const double aij = pi.a + pj.a;
    const double g = 0.5 * gamma_ * aij;
    const double du = hard::NormalVelocityChange(u, g);
    for (int k = 0; k < 3; ++k) {
      pi.v[k] -= 0.5 * du * r[k];
      pj.v[k] += 0.5 * du * r[k];
    }
    const double J = 0.5 * du;  // impulse on j (unit masses)
    virial_ += 0.5 * S(t_) * aij * J;
    ke_ += J * g;
    ++count_[i];
    ++count_[j];
    Predict(i);
    Predict(j);
  }
  HardSphereSummary& Finish(HardSphereSummary& sum, double wall) {
    sum.events = events_;
    sum.collisions = collisions_;
    sum.list_rebuilds = list_rebuilds_;
    sum.rescales = rescales_;
    sum.stale_predictions = stale_;
    sum.phi = PhiNow();
    sum.reduced_time = t_base_ + t_;
    sum.wall_seconds = wall;
    sum.events_per_second = events_ / std::max(wall, 1e-9);
    sum.reduced_pressure = last_pressure_;
    if (run_time_ > 0.0) {
      const double kT = 2.0 * (run_ke_integral_ / run_time_) / (3.0 * (n_ - 1));
      sum.reduced_pressure_run = (n_ - 1.0) / n_ + run_virial_ / (3.0 * run_time_ * n_ * kT);
    }
    double p[3] = {0, 0, 0};
    for (const auto& q : p_)
      for (int k = 0; k < 3; ++k) p[k] += q.v[k];
    sum.max_momentum_per_particle = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) / n_;
    sum.kinetic_energy_drift = ExactKineticEnergy() / ke_target_ - 1.0;
    // Free-volume extrapolation: 1/Z = (1 - phi/phi_J)/3 is linear in phi with root phi_J.
    std::vector<double> xs, ys;
    for (const auto& h : sum.history)
      if (h.pressure >= o_.fit_min_pressure && h.pressure <= o_.fit_max_pressure) {
        xs.push_back(h.phi);
        ys.push_back(1.0 / h.pressure);
      }
    sum.fit_points = xs.size();
    if (xs.size() >= 3) {
      try {
        const LinearFit f = FitLine(xs, ys);
        if (f.slope < 0.0) sum.phi_j_estimate = -f.intercept / f.slope;
      } catch (const Error&) {
      }
    }
    return sum;
  }

  const HardSphereOptions o_;
  const State* input_;  // the caller's state: radii and meta for checkpoints
  double gamma_;        // current growth rate (slowed near jamming, see slowdown_pressure)
  double last_checkpoint_ = 0.0;
  int n_ = 0;
  double L_[3], halfL_[3], w_[3];
  int nc_[3] = {1, 1, 1};
  double scale_ = 1.0, mean_r_si_ = 1.0, phi_coef_ = 0.0, a_max_ = 1.0;
  double s0_ = 0.0, t_ = 0.0, t_base_ = 0.0, grid_limit_s_ = kInf;
  double grid_phi_ = 0.0;                  // argument of the last BuildGrid
  const nlohmann::json* resume_ = nullptr; // engine state to continue from (Restore), or none
  static constexpr const char* kEngineFormat = "jampack-ls-engine-1";
  static constexpr double kResortCollisionsPerParticle = 20.0;
  // Bounding spheres are (1 + kShell) times the particle (Donev et al.'s neighbour-list shell).
  static constexpr double kShell = 0.2;
  struct Ref {
    double x[3];  // centre (the particle's position when the sphere was made)
    double rb;    // radius
  };
  std::vector<Ref> ref_;
  std::vector<std::vector<int>> nbr_;
  std::vector<Particle> p_;
  std::vector<int> id_;
  std::int64_t sorted_at_collisions_ = 0;
  std::vector<std::uint32_t> count_;
  std::vector<int> cell_, head_, next_, prev_;
  std::vector<Event> ev_;
  EventHeap heap_;
  double ke_ = 0.0, ke_target_ = 1.0;
  double window_t0_ = 0.0, ke_integral_ = 0.0, virial_ = 0.0;
  double run_virial_ = 0.0, run_ke_integral_ = 0.0, run_time_ = 0.0, last_pressure_ = 0.0;
  std::int64_t events_ = 0, collisions_ = 0, list_rebuilds_ = 0, rescales_ = 0, stale_ = 0;
};

}  // namespace

HardSphereSummary RunHardSphere(const HardSphereOptions& options, State& state, Reporter* reporter) {
  std::string why;
  if (!options.IsValid(&why)) throw Error("hard-sphere options: " + why);
  if (!state.packing.IsValid(&why)) throw Error("hard-sphere input: " + why);
  if (!state.packing.box.IsOrthorhombic()) throw Error("hard-sphere stage needs an orthorhombic box");
  if (state.packing.size() < 2) throw Error("hard-sphere stage needs at least 2 particles");
  if (state.packing.size() > std::size_t(limits::kMaxParticles))
    throw Error("hard-sphere stage handles at most 2147483647 particles");
  {
    const double ratio = state.packing.MaxRadius() / state.packing.MinRadius();
    if (!(ratio <= limits::kMaxSizeRatio)) {
      std::ostringstream s;
      s << "hard-sphere input: size ratio max/min radius " << ratio << " is above " << limits::kMaxSizeRatio
        << ", the largest the event-driven engine handles (radii " << state.packing.MinRadius() << " to "
        << state.packing.MaxRadius() << " m)";
      throw Error(s.str());
    }
  }
  const GapReport gap = MinimumGap(state.packing);
  // Round-off overlaps (as in our own jammed output, ~1e-15) are accepted; real ones are not.
  constexpr double kOverlapTolerance = 1e-10;
  if (gap.min_relative_gap < -kOverlapTolerance) {
    std::ostringstream s;
    s << "hard-sphere input: particles " << gap.i << " and " << gap.j << " overlap (relative gap "
      << gap.min_relative_gap << " of R_i+R_j); hard spheres must not overlap";
    throw Error(s.str());
  }
  const double phi0 = state.packing.PackingFraction();
  if (options.target_phi > 0.0 && state.packing.MinRadius() == state.packing.MaxRadius() &&
      options.target_phi >= M_PI / std::sqrt(18.0))
    throw Error("target phi must be below 0.7405 (the densest packing of equal spheres)");
  (void)phi0;
  Simulation sim(options, state);
  if (options.resume) {
    if (!state.meta.is_object() || !state.meta.contains("hard_sphere_engine"))
      throw Error("hard-sphere resume: the state holds no engine state (meta.hard_sphere_engine); "
                  "it is not a hard-sphere checkpoint");
    sim.ResumeFrom(&state.meta["hard_sphere_engine"]);
  }
  HardSphereSummary sum = sim.Run(reporter);
  sim.Store(state);

  // Contact network and jamming verdict.
  ContactNetworkOptions co;
  co.gap_tolerance = options.contact_gap_tolerance;
  const ContactNetwork net = FindContacts(state.packing, co);
  state.contacts.clear();
  for (const auto& pr : net.pairs) {
    Contact c;
    c.i = static_cast<Index>(pr.first);
    c.j = static_cast<Index>(pr.second);
    const Vec3 d = state.packing.position[pr.second] - state.packing.position[pr.first];
    const Vec3 m = state.packing.box.MinimumImage(d);
    c.shift = state.packing.box.ToFractional(m - d).array().round().matrix();
    state.contacts.push_back(c);
  }
  sum.contacts_nonrattler = net.contacts_nonrattler;
  sum.nonrattlers = net.n_nonrattlers;
  sum.isostatic_excess = net.isostatic_excess;
  sum.contacts_per_nonrattler = net.z_nonrattler;
  sum.rattler_fraction = net.rattler_fraction;
  sum.min_relative_gap = MinimumGap(state.packing).min_relative_gap;
  sum.q6 = ComputeBondOrder(state.packing).q6;
  {
    char buf[400];
    const long need = net.n_nonrattlers > 0 ? 3 * (long(net.n_nonrattlers) - 1) + 1 : 0;
    // The words of the one verdict (stiffness/jamming_verdict.h), with the counts beside.
    char head[96];
    std::snprintf(head, sizeof head, "hard spheres at reduced pressure %.3g", sum.reduced_pressure);
    const char* kind = net.isostatic_excess <= 2 ? "isostatic" : "hyperstatic (or gap tolerance too loose)";
    char what[256];
    if (net.n_nonrattlers == 0)
      std::snprintf(what, sizeof what, "NOT JAMMED: %s, no rigid backbone", head);
    else if (net.isostatic_excess < 0)
      std::snprintf(what, sizeof what, "NOT JAMMED: %s, contact network hypostatic", head);
    else
      std::snprintf(what, sizeof what, "JAMMED (%s): %s contact network", head, kind);
    std::snprintf(buf, sizeof buf,
                  "%s: %zu contacts among %zu non-rattlers vs isostatic %ld (excess %+ld), "
                  "Z' = %.3f, rattlers %.2f%%, Q6 = %.3f%s",
                  what, net.contacts_nonrattler, net.n_nonrattlers, need, net.isostatic_excess,
                  net.z_nonrattler, 100.0 * net.rattler_fraction, sum.q6,
                  sum.q6 > 0.1 ? " (crystalline order!)" : "");
    sum.verdict = buf;
  }
  // A result that does not meet its own criterion is not "converged": a pressure above the
  // jamming threshold needs a rigid contact network (fast growth jams a few local clusters
  // inside a gas: Z diverges with no contact within the gap tolerance), and hard spheres must
  // not overlap at the end.
  if (sum.termination == Termination::kConverged && options.jam_pressure > 0.0 &&
      sum.reduced_pressure >= options.jam_pressure && net.n_nonrattlers == 0) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "reduced pressure %.3g passed the jamming threshold at phi %.4f without a rigid contact network "
                  "(no sphere keeps 4 contacts within the gap tolerance, Q6 = %.2f: a local jam from too fast "
                  "growth (rate %g) or a crystallite; try a smaller --rate, another --seed or more spheres)",
                  sum.reduced_pressure, sum.phi, sum.q6, options.growth_rate);
    sum.termination = Termination::kFailure;
    sum.message = buf;
  }
  if (sum.termination != Termination::kFailure && sum.min_relative_gap < -kOverlapTolerance) {
    std::ostringstream m;
    m << "spheres overlap at the end (relative gap " << sum.min_relative_gap << "): numerical failure";
    sum.termination = Termination::kFailure;
    sum.message = m.str();
  }
  return sum;
}

State MakeRandomGas(const SizeDistribution& dist, std::size_t n, double phi, std::uint64_t seed) {
  Rng rng(seed);
  return MakeRandomGas(dist.Sample(n, rng), phi, seed);
}

State MakeRandomGas(const std::vector<double>& radii, double phi, std::uint64_t seed) {
  if (radii.empty()) throw Error("random gas: N must be > 0");
  if (!(phi > 0.0 && phi <= 0.3)) throw Error("random gas: initial phi must be in (0, 0.3]");
  State st;
  st.packing.radius = radii;
  std::string why;
  for (std::size_t i = 0; i < radii.size(); ++i)
    if (!std::isfinite(radii[i]) || !(radii[i] >= limits::kMinRadius && radii[i] <= limits::kMaxRadius)) {
      std::ostringstream m;
      m << "random gas: radius " << i << " is " << radii[i] << ", must be in [" << limits::kMinRadius << ", "
        << limits::kMaxRadius << "] m";
      throw Error(m.str());
    }
  if (radii.size() > std::size_t(limits::kMaxParticles)) throw Error("random gas: at most 2147483647 spheres");
  double vs = 0.0;
  for (double r : radii) vs += 4.0 / 3.0 * M_PI * r * r * r;
  const double L = std::cbrt(vs / phi);
  st.packing.box = Box::Cubic(L);
  st.packing.position.assign(radii.size(), Vec3::Zero());
  // Random sequential addition on a cell grid (cells one max diameter wide), largest first.
  std::vector<std::size_t> order(radii.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return radii[a] > radii[b]; });
  const double rmax = radii[order[0]];
  int nc = std::max(1, static_cast<int>(std::floor(L / (2.0 * rmax))));
  if (nc < 3) nc = 1;
  const double w = L / nc;
  std::vector<std::vector<std::size_t>> cells(std::size_t(nc) * nc * nc);
  Rng rng(seed ^ 0x5bd1e995ULL);
  const Box& box = st.packing.box;
  auto cell_of = [&](const Vec3& x, int c[3]) {
    for (int k = 0; k < 3; ++k) c[k] = std::min(nc - 1, static_cast<int>(x[k] / w));
  };
  for (std::size_t idx : order) {
    bool placed = false;
    for (int attempt = 0; attempt < 100000 && !placed; ++attempt) {
      const Vec3 x(rng.Uniform() * L, rng.Uniform() * L, rng.Uniform() * L);
      int c[3];
      cell_of(x, c);
      bool ok = true;
      const int span = nc == 1 ? 0 : 1;
      for (int dz = -span; dz <= span && ok; ++dz)
        for (int dy = -span; dy <= span && ok; ++dy)
          for (int dx = -span; dx <= span && ok; ++dx) {
            const int cx = (c[0] + dx + nc) % nc, cy = (c[1] + dy + nc) % nc, cz = (c[2] + dz + nc) % nc;
            for (std::size_t j : cells[(std::size_t(cz) * nc + cy) * nc + cx]) {
              const double d = box.MinimumImage(st.packing.position[j] - x).norm();
              if (d < (radii[idx] + radii[j]) * (1.0 + 1e-9)) {
                ok = false;
                break;
              }
            }
          }
      if (ok) {
        st.packing.position[idx] = x;
        cells[(std::size_t(c[2]) * nc + c[1]) * nc + c[0]].push_back(idx);
        placed = true;
      }
    }
    if (!placed) throw Error("random gas: could not place all spheres at the initial phi (too dense?)");
  }
  return st;
}

nlohmann::json HardSphereJson(const HardSphereSummary& s, const State& state, std::uint64_t seed) {
  nlohmann::json js;
  js["n"] = state.packing.size();
  js["phi"] = s.phi;
  js["reduced_pressure"] = s.reduced_pressure;
  js["phi_j_estimate"] = std::isfinite(s.phi_j_estimate) ? nlohmann::json(s.phi_j_estimate) : nlohmann::json();
  js["events"] = s.events;
  js["collisions"] = s.collisions;
  js["list_rebuilds"] = s.list_rebuilds;
  js["rescales"] = s.rescales;
  js["stale_predictions"] = s.stale_predictions;
  js["events_per_second"] = s.events_per_second;
  js["wall_seconds"] = s.wall_seconds;
  js["contacts_per_nonrattler"] = s.contacts_per_nonrattler;
  js["rattler_fraction"] = s.rattler_fraction;
  js["isostatic_excess"] = s.isostatic_excess;
  js["min_relative_gap"] = s.min_relative_gap;
  js["q6"] = s.q6;
  js["seed"] = seed;
  js["termination"] = TerminationName(s.termination);
  js["verdict"] = s.verdict;
  js["box_m"] = state.packing.box.Lengths()[0];
  return js;
}

}  // namespace jampack
