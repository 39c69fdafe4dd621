// jampack convert: read any supported packing file, write it in another format (atomically).
// --to vtk writes a directory instead: OUT/particles.vtp and OUT/contacts.vtp for one state
// (io/vtk.h; forces by StateContactForces with the contact law of each state (its law line) unless
// given on the command line; soft_options.h StateLawArgs), or for a sweep
// directory (cmd_sweep.cpp's layout) OUT/<name>/particles.vtp, OUT/<name>/contacts.vtp for
// jammed.jpk and every step-KK.jpk (of a dem --protocol directory: jammed.jpk and every
// target-KK.jpk), plus OUT/sweep.pvd and OUT/sweep-contacts.pvd with the
// packing fraction as the time value; an ensemble directory (seed-NNNN/ subdirectories) gives
// OUT/seed-NNNN/ for each seed.
#include "commands.h"
#include "sweep_dirs.h"
#include "common.h"
#include "jampack/analysis/contact_forces.h"
#include "jampack/analysis/force_chains.h"
#include "jampack/core/error.h"
#include "jampack/io/formats.h"
#include "jampack/io/vtk.h"
#include "dem_args.h"
#include "jampack/io/lammps_deck.h"
#include "soft_options.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <memory>
#include <optional>
#include <vector>

namespace jampack::app {
namespace {

namespace fs = std::filesystem;

struct ConvertOptions {
  std::string input, output, to;
  std::vector<double> box;  // LX LY LZ for x y z r tables without a "# box" comment
  double density = 2500.0;  // [kg/m^3], LAMMPS per-atom density column
  StateLawArgs law;  // contact law of the forces for --to vtk (default: each file's)
  DemArgs dem;       // --to lammps: the DEM run the deck repeats (G, nu from --shear-modulus, --poisson)
  std::int64_t dump_every = 0;
  std::string replay;  // --to lammps: a protocol run's dem.json whose schedule the deck replays
  bool json = false;
};

// OUT/particles.vtp and OUT/contacts.vtp of one state (read from `file`); returns the number of
// contacts and logs the law.
std::size_t WriteVtkPair(const State& state, const StateLawArgs& law_args, const std::string& file,
                         const fs::path& out) {
  std::string law_text;
  const ContactLaw law = law_args.ForState(state, &law_text);
  Log("convert: " + file + ": law " + law_text);
  fs::create_directories(out);
  const std::vector<PairContact> contacts = StateContactForces(state, law);
  // Percolating force chains along z (analysis/force_chains.h) as 0/1 arrays `chain`, so that a
  // Threshold on chain = 1 shows the seed paper's Fig. 3; all 0 without forces.
  const bool frictional = HasTangentialForces(state);
  std::vector<double> force;
  bool any_force = false;
  for (const PairContact& c : contacts) {
    force.push_back(c.normal_force);
    any_force = any_force || c.normal_force > 0.0;
  }
  std::vector<double> grain_chain(state.packing.size(), 0.0), contact_chain(contacts.size(), 0.0);
  if (any_force) {
    const ForceChains fc = FindForceChains(state.packing, contacts, force);
    for (std::size_t i = 0; i < grain_chain.size(); ++i) grain_chain[i] = fc.on_chain[i];
    for (const ForceChain& ch : fc.chains)
      for (std::size_t c : ch.contacts) contact_chain[c] = 1.0;
  }
  // Frictional states: rattlers by the 2-contact rule, and the tangential force of each contact.
  WriteVtkParticles(state.packing, contacts, (out / "particles.vtp").string(), {{"chain", grain_chain}},
                    RattlerMinContacts(frictional));
  NamedArrays contact_arrays = {{"chain", contact_chain}};
  if (frictional) {
    std::vector<double> ft, total;
    for (const PairContact& c : contacts) {
      ft.push_back(c.tangential.norm());
      total.push_back(std::hypot(c.normal_force, c.tangential.norm()));
    }
    contact_arrays.push_back({"tangential_force", ft});
    contact_arrays.push_back({"total_force", total});
  }
  WriteVtkContacts(state.packing, contacts, (out / "contacts.vtp").string(), contact_arrays);
  return contacts.size();
}

// A directory that exists or can be created (Error if the path is a file).
void CheckOutputDirectory(const fs::path& out) {
  if (fs::exists(out) && !fs::is_directory(out))
    throw Error("-o " + out.string() + ": exists and is not a directory (--to vtk writes a directory)");
}

// One sweep directory -> OUT/<state>/{particles,contacts}.vtp + OUT/sweep.pvd, sweep-contacts.pvd.
nlohmann::json ConvertSweepToVtk(const fs::path& dir, const StateLawArgs& law, const fs::path& out) {
  const std::vector<fs::path> states = DirectoryStates(dir);
  if (states.empty())
    throw Error(dir.string() + ": no jammed.jpk, step-*.jpk or target-*.jpk (not a sweep or dem --protocol directory?)");
  std::vector<PvdEntry> particles, contacts;
  nlohmann::json rows = nlohmann::json::array();
  for (const fs::path& file : states) {
    const State state = ReadAnyState(file.string());
    const std::string name = file.stem().string();
    const double phi = state.packing.PackingFraction();
    const std::size_t m = WriteVtkPair(state, law, file.string(), out / name);
    particles.push_back({phi, name + "/particles.vtp"});
    contacts.push_back({phi, name + "/contacts.vtp"});
    rows.push_back({{"state", file.string()}, {"phi", phi}, {"n", state.packing.size()}, {"contacts", m}});
    char buf[96];
    std::snprintf(buf, sizeof buf, "%zu spheres, %zu contacts, phi = %.9f", state.packing.size(), m, phi);
    Log("convert: " + file.string() + " -> " + (out / name).string() + "/ (vtk): " + buf);
  }
  WritePvd(particles, (out / "sweep.pvd").string());
  WritePvd(contacts, (out / "sweep-contacts.pvd").string());
  return rows;
}

// --to vtk: a state file, a sweep directory or an ensemble directory (seed-*/ sweeps).
void RunConvertVtk(const ConvertOptions& o) {
  o.law.CommandLineLaw();  // bad law values fail before any input is read
  const StateLawArgs& law = o.law;
  const fs::path in(o.input), out(o.output);
  CheckOutputDirectory(out);
  app::CheckOutputDirectory("-o", o.output);
  if (!fs::exists(in)) throw Error(o.input + ": no such file or directory");
  nlohmann::json j;
  j["input"] = o.input;
  j["output"] = o.output;
  j["format"] = "vtk";
  if (!fs::is_directory(in)) {
    const State state = ReadAnyState(o.input);
    const std::size_t m = WriteVtkPair(state, law, o.input, out);
    char buf[96];
    std::snprintf(buf, sizeof buf, "%zu spheres, %zu contacts, phi = %.6f", state.packing.size(), m,
                  state.packing.PackingFraction());
    Log("convert: " + o.input + " -> " + (out / "particles.vtp").string() + ", contacts.vtp: " + buf);
    j["states"] = {{{"state", o.input}, {"phi", state.packing.PackingFraction()}, {"n", state.packing.size()},
                    {"contacts", m}}};
  } else {
    const std::vector<fs::path> seeds = EnsembleSeeds(in);
    if (seeds.empty()) {
      j["states"] = ConvertSweepToVtk(in, law, out);
    } else {
      j["seeds"] = nlohmann::json::object();
      for (const fs::path& seed : seeds)
        j["seeds"][seed.filename().string()] = ConvertSweepToVtk(seed, law, out / seed.filename());
    }
  }
  if (o.json) std::cout << j.dump() << '\n';
}

// --to lammps: DIR/data.jampack + DIR/in.jampack running the same DEM in LAMMPS.
void RunConvertLammpsDeck(const ConvertOptions& o) {
  DemOptions dem = o.dem.Options();
  Material mat = o.dem.MaterialFor(o.law.shear_modulus, o.law.poisson, o.density);
  std::vector<DemScheduleSegment> segments;
  if (!o.replay.empty()) {
    // The run's own options, time step, damping and box history (dem.json of dem --protocol).
    nlohmann::json run;
    try {
      std::ifstream in(o.replay);
      if (!in) throw Error(o.replay + ": cannot open");
      run = nlohmann::json::parse(in);
      const DemArgs args = DemArgs::FromJson(run.at("options"));
      dem = args.Options();
      mat = args.OwnMaterial();
      dem.time_step = run.at("time_step").get<double>();
      dem.global_damping = run.at("global_damping").get<double>();
      segments = ScheduleFromJson(run.at("schedule"));
    } catch (const nlohmann::json::exception& e) {
      throw Error(o.replay + ": not the dem.json of a jampack dem --protocol run (" + e.what() + ")");
    }
    if (segments.empty()) throw Error(o.replay + ": the run has no schedule (an older or unfinished run?)");
    dem.allow_unstable = true;  // the run's own time step, already checked by it
  }
  if (dem.affine_tangential)
    throw Error("--affine-tangential has no LAMMPS equivalent (fix deform remap x does not load the tangential "
                "springs): the deck would run a different DEM");
  LammpsPairCoeff(dem, mat);  // fails on options LAMMPS cannot express, before reading
  app::CheckOutputDirectory("-o", o.output);
  if (fs::is_directory(o.input)) throw Error(o.input + ": is a directory (--to lammps converts one state)");
  State state = ReadAnyState(o.input);
  const LammpsDeckFiles f = WriteLammpsDeck(state, dem, mat, o.output, o.dump_every, segments);
  Log("convert: " + o.input + " -> " + f.input + ", " + f.data + " (LAMMPS deck): " + LammpsPairCoeff(dem, mat));
  // LAMMPS's data file has no place for pair history: say so where the user reads it.
  std::size_t springs = 0;
  for (const Contact& c : state.contacts) springs += c.tangential != Vec3::Zero();
  if (springs > 0)
    Log("convert: WARNING the tangential history of " + std::to_string(springs) + " of " +
        std::to_string(state.contacts.size()) +
        " contacts is not transferred: LAMMPS starts every contact with a zero spring, so its first steps are not "
        "this state's continuation");
  if (o.json) {
    nlohmann::json j;
    j["input"] = o.input;
    j["output"] = o.output;
    j["format"] = "lammps";
    j["data"] = f.data;
    j["deck"] = f.input;
    j["pair_coeff"] = LammpsPairCoeff(dem, mat);
    j["time_step"] = DemTimeStep(dem, mat, state);
    j["tangential_history_dropped"] = springs;
    std::cout << j.dump() << '\n';
  }
}

void RunConvert(const ConvertOptions& o) {
  if (o.to == "vtk") return RunConvertVtk(o);
  if (o.to == "lammps") return RunConvertLammpsDeck(o);
  if (std::filesystem::is_directory(o.input))
    throw Error(o.input + ": is a directory (only --to vtk converts sweep directories)");
  // Everything that can be checked without reading the input is checked first.
  const FileFormat to = o.to.empty() ? FormatFromPath(o.output) : ParseFormatName(o.to);
  CheckOutputFile("-o", o.output, /*state_format=*/o.to.empty());
  if (!(o.density > 0.0)) throw Error("--density must be > 0");
  std::optional<Vec3> box;
  if (!o.box.empty()) {
    for (double L : o.box)
      if (!(L > 0.0)) throw Error("--box lengths must be > 0");
    box = Vec3(o.box[0], o.box[1], o.box[2]);
  }

  // Tables carry no box of their own, so --box applies to them; other formats ignore it.
  State state;
  bool table = false;
  try {
    table = FormatFromPath(o.input) == FileFormat::kXyzrTable;
  } catch (const Error&) {
    // unknown extension: ReadAnyState sniffs the native magic or reports the problem
  }
  state = table ? ReadXyzrTable(o.input, box) : ReadAnyState(o.input);
  state.meta["convert"] = Provenance();  // keep the input's provenance, add ours next to it

  if (to == FileFormat::kLammpsData)
    WriteLammpsData(state, o.output, o.density);
  else
    WriteState(state, o.output, to);

  const double phi = state.packing.PackingFraction();
  char buf[64];
  std::snprintf(buf, sizeof buf, "%zu spheres, phi = %.6f", state.packing.size(), phi);
  Log("convert: " + o.input + " -> " + o.output + " (" + FormatName(to) + "): " + buf);
  if (o.json) {
    nlohmann::json j;
    j["input"] = o.input;
    j["output"] = o.output;
    j["format"] = FormatName(to);
    j["n"] = state.packing.size();
    j["phi"] = phi;
    std::cout << j.dump() << '\n';
  }
}

}  // namespace

void AddConvertCommand(CLI::App& app) {
  auto o = std::make_shared<ConvertOptions>();
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Convert a packing file between formats; --to vtk: a state or a sweep directory to ParaView files");
  cmd->add_option("input", o->input,
                  "Input file (.jpk, .xyz, .data/.lmp, .txt/.dat/.xyzr, .dump/.lammpstrj); with --to vtk also a "
                  "sweep directory (jammed.jpk, step-KK.jpk) or an ensemble of seed-NNNN/ sweeps")
      ->required();
  cmd->add_option("-o,--output", o->output,
                  "Output file (written atomically); with --to vtk a directory: particles.vtp, contacts.vtp "
                  "(sweeps: one subdirectory per state, sweep.pvd, sweep-contacts.pvd)")
      ->required();
  cmd->add_option("--to", o->to,
                  "Output format: native, xyz, lammps-data, xyzr, lammps-dump (OVITO), vtk, or lammps (a directory: "
                  "data.jampack + in.jampack, the DEM run of `jampack dem` with the --steps, --dt, ... given here)"
                  " (default: from -o)");
  cmd->add_option("--box", o->box, "Box lengths LX LY LZ [m] for x y z r tables")->expected(3);
  cmd->add_option("--density", o->density, "Particle density [kg/m^3] for LAMMPS data (default 2500)");
  o->law.AddTo(cmd, "vtk, lammps: ");
  o->dem.AddTo(cmd, /*with_material=*/false);
  cmd->add_option("--dump-every", o->dump_every, "lammps: the deck dumps every K steps (0 = only the last)");
  cmd->add_option("--replay", o->replay,
                  "lammps: DIR/dem.json of a dem --protocol run: the deck replays its box history (fix deform "
                  "segments) with its options, time step and damping (convert its DIR/start.jpk)");
  cmd->add_flag("--json", o->json, "Print a JSON summary on stdout");
  cmd->callback([o] { RunConvert(*o); });
}

}  // namespace jampack::app
