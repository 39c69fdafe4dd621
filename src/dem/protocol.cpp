// The seed paper's DEM protocol on top of RunDem (see include/jampack/dem/protocol.h).
#include "jampack/dem/protocol.h"

#include "jampack/core/error.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace jampack {
namespace {

constexpr const char* kStageNames[] = {"compress", "expand", "load", "done"};

// Global damping when the caller leaves it at 0: a relaxation time of 200 steps.
constexpr double kAutoDampingSteps = 200.0;

}  // namespace

bool DemProtocolOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  std::string inner;
  if (!dem.IsValid(&inner)) s << inner;
  else if (target_sigma_zz.empty()) s << "dem protocol: no target sigma_zz given";
  else if (!std::isfinite(rate) || rate < 0.0) s << "dem protocol: strain rate must be finite and >= 0 1/s (got " << rate << ")";
  else if (!std::isfinite(strain_per_step) || !(strain_per_step > 0.0) || strain_per_step > 1e-3)
    s << "dem protocol: strain per step must be in (0, 1e-3] (got " << strain_per_step << ")";
  else if (!std::isfinite(jam_pressure) || jam_pressure < 0.0)
    s << "dem protocol: jamming pressure must be finite and >= 0 Pa (got " << jam_pressure << ")";
  else if (!std::isfinite(unjam_fraction) || !(unjam_fraction > 0.0 && unjam_fraction < 1.0))
    s << "dem protocol: unjam fraction must be in (0, 1) (got " << unjam_fraction << ")";
  else if (!std::isfinite(strain_increment) || !(strain_increment > 0.0 && strain_increment <= 0.05))
    s << "dem protocol: strain increment must be in (0, 0.05] (got " << strain_increment << ")";
  else if (max_relax_chunks < 1) s << "dem protocol: max_relax_chunks must be >= 1 (got " << max_relax_chunks << ")";
  else if (!std::isfinite(stress_tolerance) || !(stress_tolerance > 0.0 && stress_tolerance < 1.0))
    s << "dem protocol: stress tolerance must be in (0, 1) (got " << stress_tolerance << ")";
  else if (!std::isfinite(kinetic_tolerance) || !(kinetic_tolerance > 0.0))
    s << "dem protocol: kinetic tolerance must be > 0 (got " << kinetic_tolerance << ")";
  else if (chunk < 1) s << "dem protocol: chunk must be >= 1 step (got " << chunk << ")";
  else if (max_steps < 1) s << "dem protocol: step budget must be >= 1 (got " << max_steps << ")";
  else if (!std::isfinite(servo_gain) || servo_gain < 0.0)
    s << "dem protocol: servo gain must be finite and >= 0 1/s (got " << servo_gain << ")";
  else if (dem.servo.Active() || !dem.strain_rate.isZero(0.0))
    s << "dem protocol: the protocol sets the box control itself (give no strain rate or servo target)";
  else {
    for (std::size_t k = 0; k < target_sigma_zz.size(); ++k) {
      const double t = target_sigma_zz[k];
      if (!std::isfinite(t) || !(t > 0.0)) {
        s << "dem protocol: target sigma_zz " << k + 1 << " is " << t << " Pa (must be > 0: compressive stress is positive)";
        break;
      }
      if (k > 0 && !(t > target_sigma_zz[k - 1])) {
        s << "dem protocol: target sigma_zz must increase (" << target_sigma_zz[k - 1] << " then " << t << " Pa)";
        break;
      }
    }
  }
  if (s.str().empty()) return true;
  if (why) *why = s.str();
  return false;
}

nlohmann::json ScheduleToJson(const std::vector<DemScheduleSegment>& schedule) {
  nlohmann::json j = nlohmann::json::array();
  for (const DemScheduleSegment& g : schedule) j.push_back({g.steps, g.rate[0], g.rate[1], g.rate[2]});
  return j;
}

std::vector<DemScheduleSegment> ScheduleFromJson(const nlohmann::json& j) {
  std::vector<DemScheduleSegment> out;
  for (const auto& q : j) {
    if (!q.is_array() || q.size() != 4)
      throw Error("dem schedule: segment " + std::to_string(out.size() + 1) + " is not [steps, rate_x, rate_y, rate_z]");
    out.push_back({q[0].get<std::int64_t>(), Vec3(q[1].get<double>(), q[2].get<double>(), q[3].get<double>())});
  }
  return out;
}

std::string DemProtocolSummary::BriefReport() const {
  char buf[256];
  std::snprintf(buf, sizeof buf, "dem protocol: %s, %lld steps of %.4g s (strain rate %.4g 1/s), %zu rows: %s",
                TerminationName(termination), static_cast<long long>(steps), time_step, rate, rows.size(),
                message.c_str());
  return buf;
}

DemProtocolSummary RunDemProtocol(const DemProtocolOptions& options, const Material& material, State& state,
                                  const std::function<void(const DemProtocolRow&, const State&)>& on_row,
                                  const std::function<bool(const State&)>& on_checkpoint, Reporter* reporter) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  if (!material.IsValid(&why)) throw Error("dem protocol: " + why);
  if (!state.IsValid(&why)) throw Error("dem protocol: invalid state: " + why);

  DemOptions dem = options.dem;
  dem.on_frame = nullptr;
  dem.output_every = 0;
  const double dt = DemTimeStep(dem, material, state);
  dem.time_step = dt;
  if (dem.global_damping == 0.0) dem.global_damping = 1.0 / (kAutoDampingSteps * dt);
  const double rate = options.rate > 0.0 ? options.rate : options.strain_per_step / dt;
  const double p_jam = options.jam_pressure > 0.0 ? options.jam_pressure : 0.1 * options.target_sigma_zz.front();
  const std::size_t n = state.packing.size();

  // Protocol progress: fresh, or from a checkpoint (everything the loop below keeps between
  // chunks lives in this JSON object, written to meta["dem_protocol"] after every chunk).
  nlohmann::json pj = {{"stage_index", 0}, {"target", 0}, {"steps", 0}, {"phase", "strain"},
                       {"remaining", 0.0}, {"relax_chunks", 0}, {"strain_z", 0.0}, {"points", nlohmann::json::array()}};
  if (state.meta.is_object() && state.meta.contains("dem_protocol")) {
    pj = state.meta["dem_protocol"];
    for (const char* key : {"stage_index", "target", "steps", "phase", "remaining", "relax_chunks", "strain_z", "points"})
      if (!pj.contains(key))
        throw Error(std::string("dem protocol: the state's meta.dem_protocol has no '") + key +
                    "' (not a checkpoint of this protocol?)");
    if (pj["stage_index"].get<int>() < 0 || pj["stage_index"].get<int>() > 3 ||
        pj["target"].get<std::size_t>() > options.target_sigma_zz.size())
      throw Error("dem protocol: the checkpoint's stage/target do not fit these options");
  }
  int stage = pj["stage_index"].get<int>();
  std::size_t target = pj["target"].get<std::size_t>();
  std::int64_t steps = pj["steps"].get<std::int64_t>();
  std::string phase = pj["phase"].get<std::string>();
  double remaining = pj["remaining"].get<double>();   // linear strain still to apply (signed)
  std::int64_t relax_chunks = pj["relax_chunks"].get<std::int64_t>();
  double strain_z = pj["strain_z"].get<double>();      // accumulated ln(Lz/Lz_load_start)
  std::vector<std::pair<double, double>> points;        // settled (strain_z, sigma_zz) of this target
  for (const auto& q : pj["points"]) points.push_back({q[0].get<double>(), q[1].get<double>()});
  std::vector<DemScheduleSegment> schedule;
  if (pj.contains("schedule")) schedule = ScheduleFromJson(pj["schedule"]);

  DemProtocolSummary sum;
  sum.time_step = dt;
  sum.rate = rate;
  auto row_of = [&](const char* name, int t, const DemSummary& s) {
    DemProtocolRow r;
    r.stage = name;
    r.target = t;
    r.target_sigma_zz = t >= 0 ? options.target_sigma_zz[t] : 0.0;
    r.steps = steps;
    r.time = double(steps) * dt;
    r.phi = state.packing.PackingFraction();
    r.stress = s.stress;
    r.pressure = s.pressure;
    r.contacts = s.contacts;
    r.sliding = s.sliding_contacts;
    r.z_mean = 2.0 * double(s.contacts) / double(n);
    r.kinetic = s.kinetic;
    r.elastic = s.elastic_normal + s.elastic_tangential;
    sum.rows.push_back(r);
    if (on_row) on_row(r, state);
  };
  // The next increment after a settled measurement.
  auto next_increment = [&](double szz) {
    const double t = options.target_sigma_zz[target];
    double d = -0.25 * options.strain_increment;  // compress (linear strain < 0)
    if (points.size() >= 2) {
      const auto& [e1, s1] = points[points.size() - 2];
      const auto& [e2, s2] = points.back();
      const double slope = (s2 - s1) / (e2 - e1);  // d sigma_zz / d ln Lz (< 0 when stiff)
      if (std::isfinite(slope) && slope < 0.0) d = (t - szz) / slope;
    } else if (szz > t) {
      d = 0.25 * options.strain_increment;
    }
    return std::clamp(d, -options.strain_increment, options.strain_increment);
  };

  sum.termination = Termination::kConverged;
  while (stage < 3) {
    if (steps >= options.max_steps) {
      sum.termination = Termination::kStepBudget;
      sum.message = "step budget of " + std::to_string(options.max_steps) + " exhausted in stage " + kStageNames[stage];
      break;
    }
    // This chunk: apply the increment (strain phase), hold the box (relax phase) or, in stage
    // 3 with the servo, hold sigma_zz at the target.
    const bool servo = stage == 2 && options.load == DemProtocolOptions::Load::kServo;
    dem.servo = DemServo{};
    if (servo) {
      dem.servo.stress = Vec3(0, 0, options.target_sigma_zz[target]);
      dem.servo.max_rate = rate;
      dem.servo.gain = options.servo_gain;
      phase = "servo";
    }
    Vec3 sr = Vec3::Zero();
    std::int64_t chunk = options.chunk;
    if (phase == "strain") {
      const double per_step = rate * dt;
      const auto need = static_cast<std::int64_t>(std::ceil(std::fabs(remaining) / per_step - 1e-9));
      chunk = std::max<std::int64_t>(1, std::min(chunk, need));
      const double applied = std::copysign(std::min(std::fabs(remaining), per_step * double(chunk)), remaining);
      const double r = applied / (double(chunk) * dt);  // true strain rate giving ln(L'/L) = applied
      sr = stage == 2 ? Vec3(0, 0, r) : Vec3::Constant(r);
      remaining -= applied;
      if (stage == 2) strain_z += applied;
    }
    dem.strain_rate = sr;
    dem.steps = chunk;
    const double lz_before = state.packing.box.Lengths()[2];
    const DemSummary s = RunDem(dem, material, state);
    steps += s.steps;
    const double dlnz = std::log(state.packing.box.Lengths()[2] / lz_before);  // the chunk's strain along z
    {
      Vec3 r = sr;  // the rate of a strain chunk exactly; a servo chunk's mean rate
      if (servo) r = Vec3(0, 0, dlnz / (double(s.steps) * dt));
      if (!schedule.empty() && schedule.back().rate == r) schedule.back().steps += s.steps;
      else if (s.steps > 0) schedule.push_back({s.steps, r});
    }
    if (s.termination == Termination::kFailure) {
      sum.termination = Termination::kFailure;
      sum.message = "DEM failed in stage " + std::string(kStageNames[stage]) + ": " + s.message;
      break;
    }
    const double p = s.pressure, szz = s.stress(2, 2);
    const double elastic = s.elastic_normal + s.elastic_tangential;
    if (servo) {
      strain_z += dlnz;
      const bool settled = elastic > 0.0 && s.kinetic <= options.kinetic_tolerance * elastic;
      if (settled && std::fabs(szz / options.target_sigma_zz[target] - 1.0) <= options.stress_tolerance) {
        row_of("target", int(target), s);
        if (++target == options.target_sigma_zz.size()) stage = 3;
      }
    } else if (phase == "strain") {
      if (std::fabs(remaining) <= 0.0) {
        phase = "relax";
        relax_chunks = 0;
      }
    } else {
      ++relax_chunks;
      const bool settled = (elastic > 0.0 && s.kinetic <= options.kinetic_tolerance * elastic) ||
                           relax_chunks >= options.max_relax_chunks;
      if (settled) {
        phase = "strain";
        if (stage == 0) {
          if (p >= p_jam) {
            row_of("jammed", -1, s);
            stage = 1;
            remaining = 0.25 * options.strain_increment;
          } else {
            remaining = -options.strain_increment;
          }
        } else if (stage == 1) {
          if (p <= options.unjam_fraction * p_jam) {
            row_of("unjammed", -1, s);
            stage = 2;
            points.clear();
            strain_z = 0.0;
            remaining = next_increment(szz);
          } else {
            remaining = 0.25 * options.strain_increment;
          }
        } else {
          points.push_back({strain_z, szz});
          if (std::fabs(szz / options.target_sigma_zz[target] - 1.0) <= options.stress_tolerance) {
            row_of("target", int(target), s);
            points.clear();
            points.push_back({strain_z, szz});
            if (++target == options.target_sigma_zz.size()) stage = 3;
          }
          if (stage == 2) remaining = next_increment(szz);
        }
      }
    }
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& [e, v] : points) pts.push_back({e, v});
    state.meta["dem_protocol"] = {{"stage", kStageNames[stage]}, {"stage_index", stage}, {"target", target},
                                  {"steps", steps}, {"phase", phase}, {"remaining", remaining},
                                  {"relax_chunks", relax_chunks}, {"strain_z", strain_z}, {"points", pts},
                                  {"sigma_zz", szz}, {"pressure", p}, {"schedule", ScheduleToJson(schedule)}};
    if (reporter) {
      Progress pr;
      pr.stage = "dem protocol";
      pr.fraction = stage == 3 ? 1.0 : (stage + double(target) / options.target_sigma_zz.size()) / 3.0;
      char buf[220];
      std::snprintf(buf, sizeof buf, "%s (%s): step %lld, phi %.5f, p = %.4g Pa, sigma_zz = %.4g Pa, E_kin/E_el = %.2g",
                    kStageNames[stage], phase.c_str(), static_cast<long long>(steps), state.packing.PackingFraction(), p,
                    szz, elastic > 0 ? s.kinetic / elastic : 0.0);
      pr.line = buf;
      if (!reporter->OnProgress(pr)) {
        sum.termination = Termination::kUserStopped;
        sum.message = "stopped by the reporter";
        break;
      }
    }
    if (on_checkpoint && !on_checkpoint(state)) {
      sum.termination = Termination::kUserStopped;
      sum.message = "stopped at a checkpoint (resumable)";
      break;
    }
  }
  sum.steps = steps;
  sum.global_damping = dem.global_damping;
  sum.schedule = schedule;
  if (sum.termination == Termination::kConverged)
    sum.message = "all " + std::to_string(options.target_sigma_zz.size()) + " targets reached";
  return sum;
}

}  // namespace jampack
