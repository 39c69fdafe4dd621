// jampack dem --protocol paper (apps/dem_protocol.h), without its command line (cmd_dem.cpp).
#include "dem_protocol.h"
#include "common.h"
#include "soft_options.h"

#include "jampack/analysis/contact_forces.h"
#include "jampack/core/error.h"
#include "jampack/core/size_distribution.h"
#include "jampack/dem/protocol.h"
#include "jampack/hard/lubachevsky_stillinger.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"
#include "jampack/io/state_file.h"

#include <chrono>
#include <cstdio>
#include <filesystem>

namespace jampack::app {

namespace fs = std::filesystem;

// jampack dem --protocol paper: hard-sphere start (or the input state), then RunDemProtocol;
// DIR/start.jpk, jammed.jpk, unjammed.jpk, target-KK.jpk, dem.csv, dem.json, checkpoint.jpk.
nlohmann::json RunPaperProtocol(const DemCmdArgs& a) {
  if (a.protocol != "paper") throw Error("--protocol '" + a.protocol + "': the only protocol is 'paper'");
  if (a.output.empty()) throw Error("--protocol paper needs -o DIR (an output directory)");
  DemProtocolOptions po;
  po.dem = a.dem.Options();
  po.target_sigma_zz = a.stress;
  po.strain_per_step = a.strain_per_step;
  po.jam_pressure = a.jam_pressure;
  po.stress_tolerance = a.stress_tolerance;
  po.max_steps = a.max_steps;
  po.chunk = a.chunk;
  if (a.load == "servo")
    po.load = DemProtocolOptions::Load::kServo;
  else if (a.load == "increments")
    po.load = DemProtocolOptions::Load::kIncrements;
  else
    throw Error("--load must be servo or increments (got '" + a.load + "')");
  po.servo_gain = a.dem.servo_gain;
  std::string why;
  if (!po.IsValid(&why)) throw Error(why);
  const Material mat = a.dem.OwnMaterial();
  if (!(a.checkpoint_every >= 0.0)) throw Error("--checkpoint-every must be >= 0 s");
  const fs::path dir(a.output);
  if (fs::exists(dir) && !fs::is_directory(dir)) throw Error("-o " + a.output + ": exists and is not a directory");
  CheckOutputDirectory("-o", a.output);
  const fs::path ckpt = dir / "checkpoint.jpk";
  if (a.dump_every < 0) throw Error("--dump-every must be >= 0");
  if (!a.dump.empty()) throw Error("--protocol writes its trajectory as DIR/dump/step-*.dump (--dump-every K), not --dump FILE");

  nlohmann::json opts = a.dem.ToJson();
  opts["protocol"] = "paper";
  opts["law"] = "hertz";  // the contact law later commands (analyze, moduli) read from the provenance
  opts["stress_pa"] = a.stress;
  opts["strain_per_step"] = a.strain_per_step;
  opts["jam_pressure_pa"] = a.jam_pressure;
  opts["stress_tolerance"] = a.stress_tolerance;
  opts["chunk"] = a.chunk;
  opts["load"] = a.load;
  opts["dump_every"] = a.dump_every;
  opts["shear_modulus_pa"] = mat.shear_modulus;
  opts["poisson"] = mat.poisson;
  opts["density_kg_m3"] = mat.density;

  State state;
  nlohmann::json rows = nlohmann::json::array();
  if (a.resume) {
    if (!fs::exists(ckpt)) throw Error(ckpt.string() + ": no checkpoint to resume from");
    state = ReadAnyState(ckpt.string());
    if (!state.meta.contains("dem_protocol") || !state.meta.contains("protocol_rows"))
      throw Error(ckpt.string() + ": not a checkpoint of jampack dem --protocol paper");
    rows = state.meta["protocol_rows"];
    // A run killed while writing a file leaves its temporary (the target itself is intact):
    // remove those of this directory's outputs.
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && name.find(".tmp.") != std::string::npos) fs::remove(e.path());
    }
    Log("dem: resuming from " + ckpt.string() + " at step " + std::to_string(state.meta["dem_protocol"]["steps"].get<long long>()));
  } else if (!a.input.empty()) {
    state = a.input_state ? *a.input_state : ReadAnyState(a.input);
    opts["input"] = a.input;
  } else {
    if (a.n < 2) throw Error("--n must be >= 2");
    CheckParticleCount("--n", a.n);
    if (!(a.start_phi > 0.0 && a.start_phi < 0.6)) throw Error("--start-phi must be in (0, 0.6)");
    const SizeDistribution dist = SizeDistribution::Parse(a.size_dist, a.radius);
    state = MakeRandomGas(dist, std::size_t(a.n), 0.3, a.seed);
    HardSphereOptions hs;
    hs.growth_rate = 0.1;
    hs.target_phi = a.start_phi;
    hs.jam_pressure = 0.0;
    hs.seed = a.seed;
    const HardSphereSummary h = RunHardSphere(hs, state);
    if (h.termination != Termination::kConverged) throw Error("dem: hard-sphere start failed: " + h.message);
    state.contacts.clear();
    state.velocity.clear();
    opts["n"] = a.n;
    opts["seed"] = a.seed;
    opts["radius_m"] = a.radius;
    opts["size_dist"] = a.size_dist;
    opts["start_phi"] = a.start_phi;
  }
  if (!a.resume) {
    state.meta = nlohmann::json::object();
    state.meta["provenance"] = a.provenance.is_null() ? Provenance() : a.provenance;
    state.meta["options"] = opts;
    state.meta["seed"] = a.seed;
  }
  fs::create_directories(dir);
  if (!a.resume) WriteStateFile(state, (dir / "start.jpk").string());

  const std::vector<std::string> columns = {
      "stage", "target", "target_sigma_zz [Pa]", "steps [1]", "time [s]", "phi [1]", "sigma_xx [Pa]", "sigma_yy [Pa]",
      "sigma_zz [Pa]", "pressure [Pa]", "z_mean [1]", "contacts [1]", "sliding [1]", "kinetic [J]", "elastic [J]"};
  auto write_table = [&] {
    WriteFileAtomic((dir / "dem.csv").string(), [&](std::ostream& os) {
      os << "# jampack dem --protocol paper " << Provenance()["version"].get<std::string>() << "; options: " << opts.dump() << "\n";
      os << "# stage: jammed (end of the isotropic compression), unjammed (end of the expansion), target (sigma_zz reached)\n";
      for (std::size_t k = 0; k < columns.size(); ++k) os << (k ? "," : "") << columns[k];
      os << "\n";
      char buf[64];
      for (const auto& r : rows) {
        os << r["stage"].get<std::string>() << "," << r["target"].get<int>();
        for (const char* key : {"target_sigma_zz", "steps", "time", "phi", "sigma_xx", "sigma_yy", "sigma_zz", "pressure",
                                "z_mean", "contacts", "sliding", "kinetic", "elastic"}) {
          std::snprintf(buf, sizeof buf, ",%.17g", r[key].get<double>());
          os << buf;
        }
        os << "\n";
      }
    });
  };
  auto on_row = [&](const DemProtocolRow& r, const State& st) {
    nlohmann::json j = {{"stage", r.stage}, {"target", r.target}, {"target_sigma_zz", r.target_sigma_zz},
                        {"steps", double(r.steps)}, {"time", r.time}, {"phi", r.phi}, {"sigma_xx", r.stress(0, 0)},
                        {"sigma_yy", r.stress(1, 1)}, {"sigma_zz", r.stress(2, 2)}, {"pressure", r.pressure},
                        {"z_mean", r.z_mean}, {"contacts", double(r.contacts)}, {"sliding", double(r.sliding)},
                        {"kinetic", r.kinetic}, {"elastic", r.elastic}};
    rows.push_back(j);
    char name[32];
    if (r.target >= 0) std::snprintf(name, sizeof name, "target-%02d.jpk", r.target);
    else std::snprintf(name, sizeof name, "%s.jpk", r.stage.c_str());
    State out = st;
    out.meta["row"] = j;
    WriteStateFile(out, (dir / name).string());
    write_table();
    char buf[200];
    std::snprintf(buf, sizeof buf, "%s: phi %.6f, sigma_zz = %.6g Pa, p = %.6g Pa, Z = %.3f, %zu sliding -> %s",
                  r.stage.c_str(), r.phi, r.stress(2, 2), r.pressure, r.z_mean, r.sliding, name);
    Log("dem: " + std::string(buf));
  };
  // Trajectory for OVITO: one LAMMPS dump per chunk boundary that passes a multiple of
  // --dump-every (DIR/dump/step-NNNNNNNNNNNN.dump, each written atomically: a killed run leaves
  // whole files only, and the resumed run rewrites the same ones bit for bit).
  std::int64_t dumped = state.meta.contains("dem_protocol") ? state.meta["dem_protocol"]["steps"].get<std::int64_t>() : 0;
  auto dump_frame = [&](const State& st) {
    const std::int64_t steps = st.meta["dem_protocol"]["steps"].get<std::int64_t>();
    if (a.dump_every <= 0 || steps / a.dump_every == dumped / a.dump_every) return;
    dumped = steps;
    fs::create_directories(dir / "dump");
    const std::size_t n = st.packing.size();
    NamedArrays extra;
    const char* names[] = {"vx", "vy", "vz", "omegax", "omegay", "omegaz"};
    for (int c = 0; c < 6; ++c) {
      std::vector<double> col(n);
      for (std::size_t i = 0; i < n; ++i) col[i] = c < 3 ? st.velocity[i][c] : st.angular_velocity[i][c - 3];
      extra.push_back({names[c], col});
    }
    char name[48];
    std::snprintf(name, sizeof name, "step-%012lld.dump", static_cast<long long>(steps));
    WriteLammpsDump(st, (dir / "dump" / name).string(), GeometricContacts(st.packing), extra, steps);
  };
  auto last = std::chrono::steady_clock::now();
  auto on_checkpoint = [&](const State& st) {
    dump_frame(st);
    const auto now = std::chrono::steady_clock::now();
    if (a.checkpoint_every == 0.0 || std::chrono::duration<double>(now - last).count() >= a.checkpoint_every) {
      State c = st;
      c.meta["protocol_rows"] = rows;
      WriteStateFile(c, ckpt.string());
      last = now;
    }
    return true;
  };
  LogReporter log_reporter;
  TeeReporter tee(Flags().quiet ? nullptr : &log_reporter, a.reporter);
  const DemProtocolSummary s = RunDemProtocol(po, mat, state, on_row, on_checkpoint,
                                              (Flags().quiet && !a.reporter) ? nullptr : &tee);
  Log(s.BriefReport());
  write_table();
  nlohmann::json js = {{"termination", TerminationName(s.termination)}, {"message", s.message}, {"steps", s.steps},
                       {"time_step", s.time_step}, {"strain_rate", s.rate}, {"global_damping", s.global_damping},
                       {"rows", rows}, {"options", opts},
                       {"schedule", ScheduleToJson(s.schedule)},  // [steps, rate_x, rate_y, rate_z [1/s]] (convert --replay)
                       {"provenance", a.provenance.is_null() ? Provenance() : a.provenance}};
  const JammingVerdict verdict = DemVerdict(state, mat, a.dem.friction);
  AddVerdict(js, verdict);
  Log("dem: final state: " + verdict.line);
  WriteFileAtomic((dir / "dem.json").string(), [&](std::ostream& os) { os << js.dump(2) << "\n"; });
  if (s.termination == Termination::kConverged) {
    fs::remove(ckpt);
    RemoveStaleTemporaries(ckpt.string());
  }
  if (s.termination != Termination::kConverged) throw Error("dem protocol did not finish: " + s.message);
  return js;
}

}  // namespace jampack::app
