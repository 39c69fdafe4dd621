// jampack dem: run the Cundall–Strack DEM engine (dem/dem.h) on a state; optionally a LAMMPS-style
// text dump of positions, velocities, forces, angular velocities and torques every K steps (the
// same columns the deck of `convert --to lammps` dumps, for a line-by-line comparison).
#include "commands.h"
#include "common.h"
#include "dem_args.h"
#include "jampack/core/error.h"
#include "jampack/dem/dem.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"

#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

namespace jampack::app {
namespace {

struct DemCmdArgs {
  std::string input, output, dump;
  std::int64_t dump_every = 0;
  DemArgs dem;
  bool json = false;
};

void AppendFrame(std::ostringstream& out, const DemFrame& f, const Box& box) {
  const std::size_t n = f.position->size();
  const Vec3 L = box.Lengths();
  out << "ITEM: TIMESTEP\n" << f.step << "\nITEM: NUMBER OF ATOMS\n" << n << "\nITEM: BOX BOUNDS pp pp pp\n";
  char buf[512];
  for (int k = 0; k < 3; ++k) {
    std::snprintf(buf, sizeof buf, "0 %.17g\n", L[k]);
    out << buf;
  }
  out << "ITEM: ATOMS id x y z vx vy vz fx fy fz omegax omegay omegaz tqx tqy tqz\n";
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 &x = (*f.position)[i], &v = (*f.velocity)[i], &F = (*f.force)[i], &w = (*f.angular_velocity)[i],
               &T = (*f.torque)[i];
    std::snprintf(buf, sizeof buf,
                  "%zu %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                  i + 1, x[0], x[1], x[2], v[0], v[1], v[2], F[0], F[1], F[2], w[0], w[1], w[2], T[0], T[1], T[2]);
    out << buf;
  }
}

void RunDemCommand(const DemCmdArgs& a) {
  // Options first: bad values fail before the input is read.
  DemOptions o = a.dem.Options();
  const Material mat = a.dem.OwnMaterial();
  if (a.dump_every < 0) throw Error("--dump-every must be >= 0");
  if (a.dump_every > 0 && a.dump.empty()) throw Error("--dump-every needs --dump FILE");
  State state = ReadAnyState(a.input);
  std::ostringstream dump;
  const Box box = state.packing.box;
  if (!a.dump.empty()) {
    o.output_every = a.dump_every;
    o.on_frame = [&](const DemFrame& f) {
      AppendFrame(dump, f, box);
      return true;
    };
  }
  LogReporter reporter;
  const DemSummary s = RunDem(o, mat, state, Flags().quiet ? nullptr : &reporter);
  Log(s.BriefReport());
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
  js["energy_error"] = s.energy_error;
  js["max_overlap"] = s.max_overlap;
  js["contacts"] = s.contacts;
  js["sliding_contacts"] = s.sliding_contacts;
  js["pressure"] = s.pressure;
  js["neighbor_builds"] = s.neighbor_builds;
  js["wall_seconds"] = s.wall_seconds;
  js["atom_steps_per_second"] = s.wall_seconds > 0 ? double(state.packing.size()) * double(s.steps) / s.wall_seconds : 0.0;
  nlohmann::json opts = a.dem.ToJson();
  opts["shear_modulus"] = mat.shear_modulus;
  opts["poisson"] = mat.poisson;
  opts["density"] = mat.density;
  state.meta["provenance"] = Provenance();
  state.meta["options"] = opts;
  state.meta["dem"]["summary"] = WithoutTimings(js);
  if (!a.dump.empty()) {
    const std::string text = dump.str();
    WriteFileAtomic(a.dump, [&](std::ostream& out) { out << text; });
    Log("wrote " + a.dump);
  }
  if (!a.output.empty()) {
    WriteState(state, a.output, FormatFromPath(a.output));
    Log("wrote " + a.output);
    js["output"] = a.output;
  }
  if (a.json) std::cout << js.dump(2) << std::endl;
  if (s.termination == Termination::kFailure) throw Error("dem failed: " + s.message);
}

}  // namespace

void AddDemCommand(CLI::App& app) {
  auto a = std::make_shared<DemCmdArgs>();
  CLI::App* c = app.add_subcommand(
      "dem", "Cundall-Strack DEM (Hertz + incremental Mindlin friction, Tsuji damping, velocity Verlet) of a state; "
             "the model of LAMMPS pair granular hertz/material + mindlin/force (convert --to lammps writes the deck)");
  c->add_option("input", a->input, "Input state (.jpk, .xyz, .data, x y z r table)")->required();
  a->dem.AddTo(c, /*with_material=*/true);
  c->add_option("--dump", a->dump, "LAMMPS-style text dump: id x y z vx vy vz fx fy fz omegax omegay omegaz tqx tqy tqz");
  c->add_option("--dump-every", a->dump_every, "Dump every K steps (0 = only the last step)");
  c->add_option("-o,--output", a->output, "Output state (written atomically); contacts carry the DEM history");
  c->add_flag("--json", a->json, "Print a JSON summary on stdout");
  c->callback([a] { RunDemCommand(*a); });
}

}  // namespace jampack::app
