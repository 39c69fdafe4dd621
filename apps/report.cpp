// jampack report (apps/report.h), without its command line (cmd_report.cpp): the seed paper's figures from a sweep directory (jampack sweep -o DIR).
//
// For every packing of the sweep (DIR itself, or DIR/seed-NNNN/ of an ensemble) and every state
// in it (jammed.jpk, step-KK.jpk), runs the force analysis (statistics and chains) into
// OUT/data/<packing>/<state>/, writes OUT/data/index.json listing them with the sweep's fits,
// then draws the figures with scripts/report.py (Debian's python3-matplotlib):
//   fig1_stress_coordination.png/.svg   p(phi - phi_c) and Z'(phi) with the fits and phi_c
//   fig2_force_distribution.png/.svg    P(f/<f>) at several stresses with exponential / Gaussian fits
//   fig2_participation.png/.svg         Pi(p)
//   fig3_force_chains.png/.svg          percolating force chains, lowest and highest stress, coloured by force
//   report.md, report.html              the fitted numbers next to the paper's
#include "report.h"
#include "sweep_dirs.h"
#include "common.h"

#include "jampack/core/error.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"
#include "jampack/stiffness/modes.h"
#include "jampack/stiffness/moduli.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>

#ifndef JAMPACK_SOURCE_DIR
#define JAMPACK_SOURCE_DIR "."
#endif

namespace jampack::app {
namespace {

namespace fs = std::filesystem;


nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path.string() + ": not valid JSON (" + e.what() + ")");
  }
}

// The packings of a sweep directory: DIR itself (it has sweep.json, or dem.json for a DEM
// protocol run) or its seed-*/ subdirectories.
std::vector<fs::path> SweepPackings(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw Error(dir.string() + ": not a directory (give the output directory of jampack sweep)");
  if (fs::exists(dir / "sweep.json") || IsDemRun(dir)) return {dir};
  std::vector<fs::path> out;
  for (const fs::path& seed : EnsembleSeeds(dir))
    if (fs::exists(seed / "sweep.json")) out.push_back(seed);
  if (out.empty())
    throw Error(dir.string() + ": no sweep.json (or dem.json) here or in seed-*/ (is it a jampack sweep or dem --protocol directory?)");
  return out;
}

std::string DefaultPython() { return fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3"; }

// $JAMPACK_SCRIPTS/report.py; else the installed copy beside the binary (PREFIX/bin/jampack ->
// PREFIX/share/jampack/report.py, `cmake --install`); else the source tree's scripts/report.py.
std::string DefaultScript() {
  if (const char* env = std::getenv("JAMPACK_SCRIPTS")) return (fs::path(env) / "report.py").string();
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "jampack" / "report.py";
    if (fs::exists(installed, ec)) return installed.string();
  }
  return (fs::path(JAMPACK_SOURCE_DIR) / "scripts" / "report.py").string();
}

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

nlohmann::json RunReport(const ReportArgs& a) {
  const fs::path in(a.input), out(a.output);
  CheckOutputDirectory("-o", a.output);
  const std::vector<fs::path> packings = SweepPackings(in);
  const std::string script = a.script.empty() ? DefaultScript() : a.script;
  if (!fs::exists(script)) throw Error("report script " + script + " not found (set JAMPACK_SCRIPTS or --script)");
  // Everything that can be checked before writing is checked first: the sweep files and states.
  std::vector<std::vector<fs::path>> states_of;
  std::vector<nlohmann::json> summary_of;  // each packing's sweep.json (or dem.json), parsed once
  for (const fs::path& pk : packings) {
    std::vector<fs::path> states = IsDemRun(pk) ? DemStates(pk) : SweepStates(pk);
    if (states.size() < 2)
      throw Error(pk.string() + ": " + std::to_string(states.size()) +
                  " saved state(s); the figures need the states of the steps (step-KK.jpk): run the sweep without --no-states");
    summary_of.push_back(ReadJson(pk / (IsDemRun(pk) ? "dem.json" : "sweep.json")));
    states_of.push_back(std::move(states));
  }
  std::error_code ec;
  fs::create_directories(out / "data", ec);
  if (ec || !fs::is_directory(out)) throw Error("cannot create output directory " + out.string() + ": " + ec.message());

  AnalyzeArgs analysis = a.analysis;
  analysis.forces = analysis.chains = true;  // the figures need both
  nlohmann::json index;
  index["provenance"] = a.provenance.is_null() ? Provenance() : a.provenance;
  index["sweep_dir"] = fs::absolute(in).string();
  index["packings"] = nlohmann::json::array();
  for (std::size_t k = 0; k < packings.size(); ++k) {
    const fs::path& pk = packings[k];
    const std::string name = pk == in ? std::string("packing") : pk.filename().string();
    nlohmann::json pj;
    pj["name"] = name;
    if (IsDemRun(pk)) {
      pj["dem_json"] = fs::absolute(pk / "dem.json").string();
      pj["phi_c"] = nlohmann::json();
    } else {
      pj["sweep_json"] = fs::absolute(pk / "sweep.json").string();
      pj["phi_c"] = summary_of[k].value("phi_c", nlohmann::json());
    }
    pj["states"] = nlohmann::json::array();
    const std::vector<fs::path>& states = states_of[k];
    for (const fs::path& st : states) {
      const fs::path dir = out / "data" / name / st.stem();
      const State state = ReadAnyState(st.string());
      const nlohmann::json j = AnalyzeState(state, st.string(), analysis, dir.string());
      nlohmann::json dos = nullptr;
      if (a.dos && !IsDemRun(pk)) {
        // D(omega) of the frictionless state under its law (stiffness/modes.h), as moduli --dos.
        std::string law_text;
        const ContactLaw law = analysis.law.ForState(state, &law_text);
        SpectrumOptions so;
        so.density = a.density;
        const VibrationalSpectrum v = ComputeVibrationalSpectrum(so, ForceContacts(state.packing, law), state.packing.radius);
        const fs::path csv = dir / "dos.csv";
        WriteDosTable(csv.string(), v, {"vibrational density of states of " + st.string() + " (jampack report --dos)"});
        dos = {{"file", fs::absolute(csv).string()}, {"omega_star_rad_s", v.omega_star}, {"omega_max_rad_s", v.omega_max},
               {"modes", v.omega.size()}, {"z_nonrattler", v.z_nonrattler}};
      }
      pj["states"].push_back({{"state", st.string()},
                              {"dos", dos},
                              {"analysis", fs::absolute(dir).string()},
                              {"phi", j["phi"]},
                              {"pressure_pa", j["pressure_pa"]},
                              {"sigma_zz_pa", j["sigma_pa"][2][2]},
                              {"z_mean", j["z_mean"]},
                              {"participation", j["forces"]["normal"]["participation"]},
                              {"participation_total", j["forces"].contains("total") ? j["forces"]["total"]["participation"]
                                                                                   : j["forces"]["normal"]["participation"]},
                              {"better_fit", j["forces"]["normal"]["better_fit"]},
                              {"chains", j["chains"]["count"]}});
    }
    Log("report: " + name + ": analysed " + std::to_string(states.size()) + " states");
    index["packings"].push_back(pj);
  }
  const fs::path index_path = out / "data" / "index.json";
  WriteFileAtomic(index_path.string(), [&](std::ostream& os) { os << index.dump(2) << "\n"; });

  const std::string python = a.python.empty() ? DefaultPython() : a.python;
  const std::string cmd = Quote(python) + " " + Quote(script) + " " + Quote(index_path.string()) + " " + Quote(out.string());
  Log("report: drawing figures: " + cmd);
  const int rc = std::system(cmd.c_str());
  if (rc != 0)
    throw Error("report: the figure script failed (exit status " + std::to_string(rc) + "): " + cmd +
                " (needs python3-matplotlib: bash scripts/setup.sh installs it)");
  Log("report: " + (out / "report.md").string() + " and figures in " + out.string());
  return index;
}


}  // namespace jampack::app
