// jampack import-lammps: one frame of a LAMMPS text dump (dump custom), optionally with the
// pair forces of the same timestep from a dump local of compute pair/local, into a native state
// (io/lammps_import.h has the columns, units and the force decomposition).
//
// The state keeps the LAMMPS ids (meta.lammps.ids), unit style and conversion factors
// (meta.lammps.to_si), the frame and timestep (meta.source) and this command (meta.provenance).
// Later commands: the imported state overlaps, so analyze / moduli / convert --to vtk evaluate
// their contact law at the imported geometry (StateContactForces, case 1); for LAMMPS
// `hertz/material E 0 nu` use --shear-modulus E/(2(1+nu)) --poisson nu there (jampack's
// defaults, G = 29e9 Pa and nu = 0.2, are LAMMPS's E = 69.6e9 Pa, nu = 0.2).
#include "commands.h"
#include "common.h"
#include "jampack/core/error.h"
#include "jampack/io/lammps_import.h"
#include "jampack/io/state_file.h"
#include "soft_options.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

namespace jampack::app {
namespace {

struct ImportOptions {
  std::string dump, pair_local, output, frame = "last", units, pair_columns;
  bool json = false;
  StateLawArgs law;  // for the verdict of the imported frame
};

void RunImport(const ImportOptions& o) {
  LammpsFrameOptions fo;
  if (o.frame != "last") {
    char* end = nullptr;
    const long long k = std::strtoll(o.frame.c_str(), &end, 10);
    if (o.frame.empty() || *end != '\0' || k < 0)
      throw Error("--frame must be a frame index (0, 1, ...) or 'last', got '" + o.frame + "'");
    fo.frame = static_cast<std::size_t>(k);
  }
  if (!o.units.empty()) {
    LammpsUnitStyle(o.units);  // fails before any input is read
    fo.units = o.units;
  }
  std::vector<std::string> columns;
  {
    std::istringstream in(o.pair_columns);
    for (std::string w; in >> w;) columns.push_back(w);
  }
  if (!columns.empty() && o.pair_local.empty()) throw Error("--pair-local-columns needs --pair-local FILE");

  o.law.CommandLineLaw();  // validated before the input is read
  CheckOutputFile("-o", o.output, /*state_format=*/false);  // always native, whatever the name
  LammpsFrame frame = ReadLammpsDumpFrame(o.dump, fo);
  for (const std::string& note : frame.notes) Log("import-lammps: note: " + note);
  nlohmann::json j;
  j["input"] = o.dump;
  j["output"] = o.output;
  j["frame"] = frame.frame;
  j["frames"] = frame.frames;
  j["timestep"] = frame.timestep;
  j["units"] = frame.units.style;
  j["n"] = frame.state.packing.size();
  j["phi"] = frame.state.packing.PackingFraction();
  if (!o.pair_local.empty()) {
    const PairLocalSummary s = ReadLammpsPairLocal(o.pair_local, frame, columns);
    j["pair_local"] = {{"file", o.pair_local}, {"rows", s.rows}, {"contacts", s.contacts},
                       {"skipped_zero_force", s.skipped}, {"tangential", s.tangential},
                       {"force_mismatch", std::isfinite(s.force_mismatch) ? nlohmann::json(s.force_mismatch)
                                                                         : nlohmann::json()}};
    char buf[160];
    std::snprintf(buf, sizeof buf, "%zu contacts from %zu rows (%zu without force)", s.contacts, s.rows, s.skipped);
    std::string line = "import-lammps: " + o.pair_local + ": " + buf;
    if (std::isfinite(s.force_mismatch)) {
      std::snprintf(buf, sizeof buf, "; per-atom forces reproduced to %.3g (relative)", s.force_mismatch);
      line += buf;
    }
    Log(line);
  }
  frame.state.meta["provenance"] = Provenance();
  // The one verdict of the imported frame, under the law given on the command line (default:
  // the seed's Hertz glass).
  const JammingVerdict verdict = StateVerdict(frame.state.packing, o.law.CommandLineLaw());
  AddVerdict(j, verdict);
  WriteStateFile(frame.state, o.output);
  char buf[160];
  std::snprintf(buf, sizeof buf, "frame %zu of %zu (timestep %lld), %zu spheres, phi = %.6f, units %s", frame.frame,
                frame.frames, static_cast<long long>(frame.timestep), frame.state.packing.size(),
                frame.state.packing.PackingFraction(), frame.units.style.c_str());
  Log("import-lammps: " + o.dump + " -> " + o.output + ": " + buf);
  Log("import-lammps: " + verdict.line);
  if (o.json) std::cout << j.dump() << '\n';
}

}  // namespace

void AddImportCommand(CLI::App& app) {
  auto o = std::make_shared<ImportOptions>();
  CLI::App* cmd = app.add_subcommand(
      "import-lammps", "Import one frame of a LAMMPS dump (and its compute pair/local forces) as a native state");
  cmd->add_option("dump", o->dump,
                  "LAMMPS text dump (dump custom): id, x y z | xu yu zu | xs ys zs, radius | diameter; optional type, "
                  "vx vy vz, omegax omegay omegaz, fx fy fz; box pp pp pp")
      ->required();
  cmd->add_option("-o,--output", o->output, "Native state file to write (atomically)")->required();
  cmd->add_option("--frame", o->frame, "Frame to read: index from 0, or 'last' (default)");
  cmd->add_option("--units", o->units,
                  "LAMMPS unit style of the dump: si, cgs or micro (default: the dump's ITEM: UNITS, else si)");
  cmd->add_option("--pair-local", o->pair_local,
                  "dump local of compute property/local patom1 patom2 + compute pair/local: the contacts and "
                  "their forces at the frame's timestep");
  cmd->add_option("--pair-local-columns", o->pair_columns,
                  "Meaning of each --pair-local column, e.g. 'patom1 patom2 dist eng force fx fy fz p1 p2 p3' "
                  "(- skips one; default: the file's column names)");
  cmd->add_flag("--json", o->json, "Print a JSON summary on stdout");
  o->law.AddTo(cmd, "For the verdict of the imported frame: ");
  cmd->callback([o] { RunImport(*o); });
}

}  // namespace jampack::app
