// `jampack analyze` of one state (apps/analyze.h) around the library's AnalyzeState
// (analysis/analyze.h): the flags, the contact law, and the CSV tables and analysis.json;
// shared by `jampack analyze`, `jampack report` and the Python module's analyze().
#include "analyze.h"
#include "common.h"
#include "jampack/core/error.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"

#include <filesystem>

namespace jampack::app {
namespace fs = std::filesystem;

namespace {

int AxisIndex(const std::string& a) {
  if (a == "x") return 0;
  if (a == "y") return 1;
  if (a == "z") return 2;
  throw Error("--axis '" + a + "': use x, y or z");
}

}  // namespace

void AnalyzeArgs::AddTo(CLI::App* c) {
  c->add_flag("--forces", forces, "Force statistics: P(f/<f>) (linear and log bins), exponential and Gaussian fits, Pi");
  c->add_flag("--chains", chains, "Percolating force chains (seed paper's rule) along --axis");
  c->add_flag("--gr", gr, "Radial distribution g(r) with the contact peak and the split second peak");
  c->add_flag("--sk", sk, "Structure factor S(k): direct sum at small k and FFT on a density grid; S(k_min), small-k slope");
  c->add_flag("--order", order, "Bond orientational order Q4, Q6 (global and local) and contact-number distribution");
  c->add_option("--axis", axis, "Force chains: direction of 'down' (x, y or z; default z)");
  c->add_option("--layer", chain_options.layer, "Force chains: top/bottom layer thickness [mean diameters] (default 1)");
  c->add_option("--bins", force_stats.linear_bins, "P(f): linear bins (default 25)");
  c->add_option("--fmax", force_stats.linear_max, "P(f): linear bins cover [0, fmax <f>) (default 5)");
  c->add_option("--log-bins", force_stats.log_bins, "P(f): logarithmic bins (default 20)");
  c->add_option("--tail-from", force_stats.tail_from, "P(f): exponential fit over f/<f> >= this (default 1)");
  c->add_option("--gr-bin", gr_options.bin_width, "g(r): bin width [mean diameters] (default 0.002)");
  c->add_option("--gr-rmax", gr_options.r_max, "g(r): range [mean diameters] (default 3, or half the box if smaller)")
      ->each([this](const std::string&) { gr_rmax_given = true; });
  c->add_option("--sk-grid", sk_options.grid, "S(k): FFT grid points per side (even, >= 8; default 128)");
  c->add_option("--sk-kmax", sk_options.k_max, "S(k): direct sum up to |k| = kmax 2 pi / L (default 10)");
  c->add_option("--sk-window", sk_window, "S(k): mass assignment cic or tsc (default cic)");
  c->add_option("--bond-cutoff", bond_cutoff, "Q4/Q6: bond when r < cutoff (R_i + R_j) (default 1.2)");
  law.AddTo(c);
}

AnalysisOptions AnalyzeArgs::ToOptions() const {
  AnalysisOptions o;
  o.forces = forces;
  o.chains = chains;
  o.gr = gr;
  o.sk = sk;
  o.order = order;
  o.force_stats = force_stats;
  o.chain_options = chain_options;
  o.chain_options.axis = AxisIndex(axis);
  o.gr_options = gr_options;
  o.gr_rmax_given = gr_rmax_given;
  o.sk_options = sk_options;
  if (sk_window == "cic")
    o.sk_options.window = MassAssignment::kCic;
  else if (sk_window == "tsc")
    o.sk_options.window = MassAssignment::kTsc;
  else
    throw Error("--sk-window '" + sk_window + "': use cic or tsc");
  o.bond_cutoff = bond_cutoff;
  return o;
}

nlohmann::json AnalyzeState(const State& state, const std::string& source, const AnalyzeArgs& args,
                            const std::string& dir) {
  const AnalysisOptions options = args.ToOptions();  // bad options fail before any work
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  std::string law_text = args.law_description;
  const ContactLaw law = args.law_override ? *args.law_override : args.law.ForState(state, &law_text);
  AnalysisResult r;
  try {
    r = jampack::AnalyzeState(state, law, options);
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
  if (options.sk)
    Log("analyze: S(k) FFT route on a " + std::to_string(r.summary["sk"]["grid"].get<int>()) + "^3 grid took " +
        std::to_string(r.sk_fft_seconds) + " s");

  nlohmann::json j = std::move(r.summary);
  j["provenance"] = args.provenance.is_null() ? Provenance() : args.provenance;
  j["input"] = source;
  j["input_meta"] = state.meta;
  j["law"] = law_text;
  const std::string provenance = "input " + source + "; " + Provenance()["program"].get<std::string>() + " " +
                                 Provenance()["version"].get<std::string>() + " (" +
                                 Provenance()["git"].get<std::string>() + ")";
  // The tables and analysis.json are written only once everything is computed, so that a bad
  // input or option leaves no output directory behind.
  const fs::path out(dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out)) throw Error("cannot create output directory " + dir + ": " + ec.message());
  for (const AnalysisTable& t : r.tables)
    WriteCsvTable((out / t.file).string(), {t.title, provenance}, t.columns, t.rows);
  WriteFileAtomic((out / "analysis.json").string(), [&](std::ostream& os) { os << j.dump(2) << "\n"; });
  return j;
}

}  // namespace jampack::app
