#pragma once
// The seed paper's DEM protocol (Makse, Johnson & Schwartz): a frictional packing is compressed
// isotropically by strain control until it jams, expanded back until it just unjams (just below
// phi_c), then compressed along z by a stress-controlled servo to each target sigma_zz, where it
// is held until it has settled. Built on RunDem (dem.h) in chunks of `chunk` steps: between
// chunks the control reads the stress (virial + kinetic, compressive positive) and sets the box
// strain rate for the next chunk.
//
// The box moves in strain increments, each followed by a relaxation at fixed box (rate 0) until
// the kinetic energy is below kinetic_tolerance x the elastic energy (or max_relax_chunks chunks
// have passed, which an unjammed packing needs: it has no elastic energy), and only settled
// states are measured (quasi-static, as the paper's "compressions and expansions"):
//   1 compress  isotropic increments of linear strain -strain_increment until the settled
//               p >= jam_pressure ("jammed").
//   2 expand    isotropic increments +strain_increment / 4 until the settled p <= unjam_fraction
//               x jam_pressure ("unjammed": just below phi_c).
//   3 load      for each target sigma_zz (increasing), along z only (x and y fixed), until the
//               settled |sigma_zz / target - 1| <= stress_tolerance ("target"):
//               kServo (default): the stress servo of dem.h (DemServo, sigma_zz held at the
//                 target, largest rate `rate`, gain servo_gain) runs chunk after chunk; the
//                 target is reached when the kinetic energy is below kinetic_tolerance x the
//                 elastic energy and sigma_zz is within the tolerance.
//               kIncrements: increments of strain, the first -strain_increment / 4, then the
//                 secant step from the last two settled (strain, sigma_zz) points, clamped to
//                 +-strain_increment, each followed by a relaxation.
// Each increment is applied at the strain rate `rate` [1/s] (0 = strain_per_step / dt), in
// chunks of `chunk` steps. Global damping (DemOptions::global_damping; 0 = 1 / (200 dt))
// removes the kinetic energy during the relaxations.
//
// Checkpoints: the whole protocol state lives in State::meta["dem_protocol"] (stage, target
// index, steps done) and the State itself, written at chunk boundaries by on_checkpoint; a run
// started from such a state continues where it stopped and, because every chunk starts from a
// state that round-trips exactly through the native file, gives the same result bit for bit.
#include "jampack/dem/dem.h"

#include <functional>
#include <string>
#include <vector>

namespace jampack {

struct DemProtocolOptions {
  DemOptions dem;                   // engine settings; steps, strain_rate, on_frame are set here
  std::vector<double> target_sigma_zz;  // [Pa], > 0 and increasing (required)
  double rate = 0.0;                // strain rate magnitude [1/s]; 0 = strain_per_step / dt
  double strain_per_step = 2e-6;    // used when rate = 0
  double strain_increment = 1e-3;   // largest linear strain of one increment (before a relaxation)
  std::int64_t max_relax_chunks = 50;  // a relaxation ends after this many chunks at the latest
  double jam_pressure = 0.0;        // [Pa] end of stage 1; 0 = 0.1 x the first target
  double unjam_fraction = 0.01;     // stage 2 ends at p <= unjam_fraction x jam_pressure
  double stress_tolerance = 0.01;   // relative, on sigma_zz at a target
  double kinetic_tolerance = 1e-4;  // settled when kinetic <= this x elastic energy
  std::int64_t chunk = 200;         // steps between control updates (>= 1)
  enum class Load { kServo, kIncrements };
  Load load = Load::kServo;         // how stage 3 reaches each target (see above)
  double servo_gain = 0.0;          // [1/s] DemServo::gain in stage 3; 0 = 10 x rate
  std::int64_t max_steps = 50000000;  // budget over the whole protocol
  bool IsValid(std::string* why) const;
};

// One line of the protocol's table: the state at a target (stage 3) or at the end of stages 1, 2.
struct DemProtocolRow {
  std::string stage;            // "jammed", "unjammed", "target"
  int target = -1;              // index into target_sigma_zz (stage 3), else -1
  double target_sigma_zz = 0.0; // [Pa]
  std::int64_t steps = 0;       // steps done since the start of the protocol
  double time = 0.0;            // [s]
  double phi = 0.0;
  Mat3 stress = Mat3::Zero();   // virial + kinetic [Pa], compressive positive
  double pressure = 0.0;        // [Pa]
  double z_mean = 0.0;          // 2 contacts / N
  std::size_t contacts = 0, sliding = 0;
  double kinetic = 0.0, elastic = 0.0;  // [J]
};

// One segment of the box's history: `steps` steps at the constant true strain rate `rate`
// [1/s] (in servo chunks, the chunk's mean rate ln(L_end / L_start) / (steps dt)). Consecutive
// chunks at the same rate are merged. The schedule replays the protocol's box moves in LAMMPS
// (io/lammps_deck.h, WriteLammpsDeck with segments).
struct DemScheduleSegment {
  std::int64_t steps = 0;
  Vec3 rate = Vec3::Zero();
};

// The schedule as JSON, [[steps, rate_x, rate_y, rate_z], ...] (checkpoints, dem.json), and back
// (Error naming the segment on a malformed entry).
nlohmann::json ScheduleToJson(const std::vector<DemScheduleSegment>& schedule);
std::vector<DemScheduleSegment> ScheduleFromJson(const nlohmann::json& j);

struct DemProtocolSummary {
  Termination termination = Termination::kFailure;
  std::string message;
  std::vector<DemProtocolRow> rows;  // this run's rows (a resumed run: the rows after the resume)
  std::int64_t steps = 0;            // steps done in total (including before a resume)
  double time_step = 0.0;            // [s]
  double rate = 0.0;                 // [1/s]
  double global_damping = 0.0;       // gamma used [1/s]
  std::vector<DemScheduleSegment> schedule;  // the box's history since the protocol's start (resumes included)
  std::string BriefReport() const;
};

// on_row: called with every row and the state at that moment (for files); on_checkpoint: called
// after every chunk with the state (meta["dem_protocol"] set); either may be empty. Returning
// false from on_checkpoint stops the run (kUserStopped; resumable from that state).
DemProtocolSummary RunDemProtocol(const DemProtocolOptions& options, const Material& material, State& state,
                                  const std::function<void(const DemProtocolRow&, const State&)>& on_row = {},
                                  const std::function<bool(const State&)>& on_checkpoint = {},
                                  Reporter* reporter = nullptr);

}  // namespace jampack
