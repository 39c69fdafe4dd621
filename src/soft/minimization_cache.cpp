// Keys and exact JSON of finished minimisations (minimization_cache.h).
#include "jampack/soft/minimization_cache.h"

#include "jampack/core/error.h"

#include <cstring>
#include <string>

namespace jampack {
namespace {

// FNV-1a, 64 bit.
struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void Bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ull;
    }
  }
  void D(double x) { Bytes(&x, sizeof x); }
  void I(std::int64_t x) { Bytes(&x, sizeof x); }
};

// Indexed by the stored number (the enum's order, core/termination.h: new values at the end).
const Termination kTerminations[] = {Termination::kConverged,       Termination::kEventBudget,
                                     Termination::kTimeBudget,      Termination::kWallBudget,
                                     Termination::kUserStopped,     Termination::kFailure,
                                     Termination::kIterationBudget, Termination::kMinimizationBudget,
                                     Termination::kStepBudget};

}  // namespace

std::uint64_t MinimizationKey(const MinimizerOptions& o, const ContactLaw& law, const Packing& pk) {
  Fnv f;
  const char tag[] = "jampack-minimization-1";
  f.Bytes(tag, sizeof tag);
  // Options that shape the result (threads, report_every and cache do not).
  f.I(std::int64_t(o.method));
  f.D(o.force_tolerance);
  f.I(o.max_iterations);
  f.D(o.max_wall_seconds);
  f.D(o.unjammed_energy);
  f.I(o.stall_iterations);
  f.I(o.accept_roundoff_floor);
  f.D(o.roundoff_factor);
  f.I(o.floor_patience);
  f.D(o.verlet_skin);
  f.D(o.target_pressure);
  f.D(o.pressure_tolerance);
  f.D(static_cast<double>(static_cast<int>(o.relax_cell)));
  f.D(o.max_phi);
  const FireParameters& p = o.fire;
  for (double x : {p.dt_start, p.dt_max, p.dt_min, p.f_inc, p.f_dec, p.alpha_start, p.f_alpha, p.max_displacement})
    f.D(x);
  for (std::int64_t x : {std::int64_t(p.n_delay), std::int64_t(p.max_uphill), std::int64_t(p.initial_delay),
                         std::int64_t(p.half_step_back)})
    f.I(x);
  f.I(o.lbfgs_memory);
  f.I(o.lbfgs_precondition);
  f.D(o.lbfgs_max_step);
  f.D(o.lbfgs_max_step_overlaps);
  f.I(o.lbfgs_max_restarts);
  f.I(o.record_energies);
  // The law.
  f.I(std::int64_t(law.kind));
  for (double x : {law.material.shear_modulus, law.material.poisson, law.material.density, law.material.friction,
                   law.epsilon, law.alpha})
    f.D(x);
  // The packing.
  f.I(std::int64_t(pk.size()));
  const Mat3& h = pk.box.h();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) f.D(h(r, c));
  for (double r : pk.radius) f.D(r);
  for (const Vec3& x : pk.position) f.Bytes(x.data(), 3 * sizeof(double));
  return f.h;
}

nlohmann::json MinimizerSummaryToJson(const MinimizerSummary& s) {
  nlohmann::json st = nlohmann::json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) st.push_back(s.stress(r, c));
  return {{"termination", int(s.termination)},
          {"message", s.message},
          {"method", int(s.method)},
          {"iterations", s.iterations},
          {"evaluations", s.evaluations},
          {"neighbor_builds", s.neighbor_builds},
          {"restarts", s.restarts},
          {"rejected_steps", s.rejected_steps},
          {"initial_energy", s.initial_energy},
          {"energy", s.energy},
          {"residual", s.residual},
          {"max_force", s.max_force},
          {"mean_contact_force", s.mean_contact_force},
          {"roundoff_floor", s.roundoff_floor},
          {"pressure", s.pressure},
          {"stress", st},
          {"max_overlap", s.max_overlap},
          {"box_scale", s.box_scale},
          {"contacts", s.contacts},
          {"unjammed", s.unjammed},
          {"roundoff_limited", s.roundoff_limited},
          {"stalled", s.stalled},
          {"accepted_steps", s.accepted_steps},
          {"energy_increases", s.energy_increases},
          {"max_energy_increase", s.max_energy_increase},
          {"energy_history", s.energy_history},
          {"nlopt_result", s.nlopt_result},
          {"wall_seconds", s.wall_seconds}};
}

MinimizerSummary MinimizerSummaryFromJson(const nlohmann::json& j) {
  MinimizerSummary s;
  try {
    const int t = j.at("termination").get<int>();
    if (t < 0 || t >= int(std::size(kTerminations))) throw Error("termination out of range");
    s.termination = kTerminations[t];
    s.message = j.at("message").get<std::string>();
    const int m = j.at("method").get<int>();
    if (m < 0 || m > 2) throw Error("method out of range");
    s.method = MinimizerOptions::Method(m);
    s.iterations = j.at("iterations").get<std::int64_t>();
    s.evaluations = j.at("evaluations").get<std::int64_t>();
    s.neighbor_builds = j.at("neighbor_builds").get<std::int64_t>();
    s.restarts = j.at("restarts").get<std::int64_t>();
    s.rejected_steps = j.at("rejected_steps").get<std::int64_t>();
    s.initial_energy = j.at("initial_energy").get<double>();
    s.energy = j.at("energy").get<double>();
    s.residual = j.at("residual").get<double>();
    s.max_force = j.at("max_force").get<double>();
    s.mean_contact_force = j.at("mean_contact_force").get<double>();
    s.roundoff_floor = j.at("roundoff_floor").get<double>();
    s.pressure = j.at("pressure").get<double>();
    const nlohmann::json& st = j.at("stress");
    if (!st.is_array() || st.size() != 9) throw Error("stress is not 9 numbers");
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) s.stress(r, c) = st.at(std::size_t(3 * r + c)).get<double>();
    s.max_overlap = j.at("max_overlap").get<double>();
    s.box_scale = j.at("box_scale").get<double>();
    s.contacts = j.at("contacts").get<std::size_t>();
    s.unjammed = j.at("unjammed").get<bool>();
    s.roundoff_limited = j.at("roundoff_limited").get<bool>();
    s.stalled = j.at("stalled").get<bool>();
    s.accepted_steps = j.at("accepted_steps").get<std::int64_t>();
    s.energy_increases = j.at("energy_increases").get<std::int64_t>();
    s.max_energy_increase = j.at("max_energy_increase").get<double>();
    s.energy_history = j.at("energy_history").get<std::vector<double>>();
    s.nlopt_result = j.at("nlopt_result").get<std::string>();
    s.wall_seconds = j.at("wall_seconds").get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("minimisation summary: ") + e.what());
  }
  return s;
}

}  // namespace jampack
