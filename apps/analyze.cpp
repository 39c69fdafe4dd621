// The analysis of one state (apps/analyze.h): force statistics, force chains, structure and
// order into CSV tables (with units) and analysis.json; shared by `jampack analyze`, `jampack
// report` and the Python module's analyze().
#include "analyze.h"
#include "common.h"
#include "jampack/analysis/bond_order.h"
#include "jampack/analysis/contact_forces.h"
#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"
#include "jampack/stiffness/moduli.h"
#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>

namespace jampack::app {
namespace fs = std::filesystem;

namespace {

// The tables of one analysis, written only once everything has been computed, so that a bad
// input or option leaves no output directory behind.
struct PendingTables {
  std::vector<std::function<void()>> writes;
  void Csv(const std::string& path, std::vector<std::string> comments, std::vector<std::string> columns,
           std::vector<std::vector<double>> rows) {
    writes.push_back([path, comments = std::move(comments), columns = std::move(columns), rows = std::move(rows)] {
      WriteCsvTable(path, comments, columns, rows);
    });
  }
};

nlohmann::json FitJson(const ForceFit& f, bool gaussian) {
  if (!f.valid) return {{"valid", false}, {"bins", f.bins}};
  nlohmann::json j = {{"valid", true}, {"amplitude", f.amplitude}, {"bins", f.bins},
                      {"reduced_chi2", std::isfinite(f.quality) ? nlohmann::json(f.quality) : nlohmann::json()},
                      {"tail_reduced_chi2", std::isfinite(f.tail_quality) ? nlohmann::json(f.tail_quality) : nlohmann::json()}};
  if (gaussian) {
    j["centre"] = f.centre;
    j["width"] = f.width;
  } else {
    j["rate"] = f.rate;
  }
  return j;
}

void WriteHistogram(PendingTables& tables, const ForceHistogram& h, const std::string& path, const std::string& what,
                    const std::string& provenance) {
  std::vector<std::vector<double>> rows;
  for (std::size_t k = 0; k < h.count.size(); ++k)
    rows.push_back({h.lo[k], h.hi[k], h.centre[k], h.density[k], static_cast<double>(h.count[k])});
  tables.Csv(path, {"jampack analyze: " + what + "; x = f/<f>, P normalised over all contacts", provenance},
                {"x_lo [1]", "x_hi [1]", "x [1]", "P [1]", "count [1]"}, rows);
}

// Statistics of one kind of force: JSON summary and its two histogram tables.
nlohmann::json ForceBlock(PendingTables& tables, const std::vector<double>& f, const ForceStatisticsOptions& o, const std::string& kind,
                          const fs::path& dir, const std::string& provenance) {
  const ForceStatistics st = ComputeForceStatistics(f, o);
  WriteHistogram(tables, st.linear, (dir / ("forces_" + kind + "_linear.csv")).string(), kind + " forces, linear bins", provenance);
  WriteHistogram(tables, st.log, (dir / ("forces_" + kind + "_log.csv")).string(), kind + " forces, logarithmic bins", provenance);
  return {{"contacts", st.m},
          {"mean_n", st.mean},
          {"max_n", st.max},
          {"f2_over_f_squared", st.ratio},
          {"participation", st.participation},
          {"exponential_tail", FitJson(st.exponential, false)},
          {"gaussian", FitJson(st.gaussian, true)},
          {"better_fit", st.BetterFit()}};
}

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

void AnalyzeArgs::SelectAllIfNoneGiven() {
  if (!(forces || chains || gr || sk || order)) forces = chains = gr = sk = order = true;
}

nlohmann::json AnalyzeArgs::ToJson() const {
  return {{"forces", forces},
          {"chains", chains},
          {"gr", gr},
          {"sk", sk},
          {"order", order},
          {"axis", axis},
          {"layer_diameters", chain_options.layer},
          {"bins", force_stats.linear_bins},
          {"fmax", force_stats.linear_max},
          {"log_bins", force_stats.log_bins},
          {"tail_from", force_stats.tail_from},
          {"bond_cutoff", bond_cutoff},
          {"gr_bin_diameters", gr_options.bin_width},
          {"gr_rmax_diameters", gr_options.r_max},
          {"sk_grid", sk_options.grid},
          {"sk_kmax", sk_options.k_max},
          {"sk_window", sk_window}};
}

nlohmann::json AnalyzeState(const State& state, const std::string& source, AnalyzeArgs args, const std::string& dir) {
  const bool everything = !(args.forces || args.chains || args.gr || args.sk || args.order);
  args.SelectAllIfNoneGiven();
  args.chain_options.axis = AxisIndex(args.axis);
  std::string why;
  if (!args.force_stats.IsValid(&why)) throw Error(why);
  if (!args.chain_options.IsValid(&why)) throw Error(why);
  if (!state.packing.IsValid(&why)) throw Error(source + ": " + why);
  const Packing& p = state.packing;
  const std::size_t n = p.size();

  const fs::path out(dir);
  PendingTables tables;

  nlohmann::json j;
  j["provenance"] = args.provenance.is_null() ? Provenance() : args.provenance;
  j["input"] = source;
  j["input_meta"] = state.meta;
  j["options"] = args.ToJson();
  const std::string provenance = "input " + source + "; " + Provenance()["program"].get<std::string>() + " " +
                                 Provenance()["version"].get<std::string>() + " (" +
                                 Provenance()["git"].get<std::string>() + ")";
  std::string law_text = args.law_description;
  const ContactLaw law = args.law_override ? *args.law_override : args.law.ForState(state, &law_text);
  j["law"] = law_text;

  // The contact network and its forces by the one rule of StateContactForces: the law's forces
  // if the state overlaps, else forces stored in the state, else the geometric contacts of a
  // hard-sphere state without forces (then only the structure is analysed).
  const std::vector<PairContact> contacts = StateContactForces(state, law);
  bool soft = false;
  for (const PairContact& c : contacts) soft = soft || c.normal_force > 0.0;
  if (!soft) {
    if (!everything && (args.forces || args.chains))
      throw Error(source + ": no contact forces under the " + law_text +
                  " (a hard-sphere state without overlaps; compress it first, e.g. jampack compress --pressure)");
    args.forces = args.chains = false;
    j["note"] = "hard-sphere state (no overlap above 1e-10 of R_i + R_j, no stored forces): geometric contacts, "
                "no force analysis";
  }
  j["has_forces"] = soft;
  const std::vector<int> degree = ContactCoordination(n, contacts);
  // Frictional states (stored tangential forces): stress with the tangential forces, torque
  // balance, and the frictional rattler rule (fewer than 2 contacts).
  const bool frictional = HasTangentialForces(state);
  const std::vector<char> rattler = ContactRattlers(n, contacts, RattlerMinContacts(frictional));
  const Mat3 sigma = ContactStress(p, contacts);
  std::vector<double> fn;
  for (const PairContact& c : contacts) fn.push_back(c.normal_force);
  std::size_t n_rattlers = 0;
  for (char r : rattler) n_rattlers += r;
  j["n"] = n;
  j["phi"] = p.PackingFraction();
  j["box_m"] = {p.box.Lengths()(0), p.box.Lengths()(1), p.box.Lengths()(2)};
  j["contacts"] = contacts.size();
  j["z_mean"] = 2.0 * contacts.size() / static_cast<double>(n);
  j["rattler_fraction"] = static_cast<double>(n_rattlers) / static_cast<double>(n);
  j["pressure_pa"] = sigma.trace() / 3.0;
  j["sigma_pa"] = {{sigma(0, 0), sigma(0, 1), sigma(0, 2)}, {sigma(1, 0), sigma(1, 1), sigma(1, 2)},
                   {sigma(2, 0), sigma(2, 1), sigma(2, 2)}};
  j["residual_force"] = soft ? nlohmann::json(ResidualForce(contacts, n)) : nlohmann::json();
  j["frictional"] = frictional;
  j["rattler_rule"] = frictional ? "fewer than 2 contacts, recursively (frictional)"
                                 : "fewer than 4 contacts, recursively (frictionless)";
  j["residual_torque"] = soft && frictional ? nlohmann::json(ResidualTorque(p, contacts)) : nlohmann::json();

  if (args.forces) {
    nlohmann::json fj;
    fj["normal"] = ForceBlock(tables, fn, args.force_stats, "normal", out, provenance);
    // Tangential forces exist only in states that carry them (frictional stages, imports).
    std::vector<double> ft, ftot;
    for (const Contact& c : state.contacts) {
      ft.push_back(c.tangential.norm());
      ftot.push_back(std::hypot(c.normal_force, c.tangential.norm()));
    }
    bool any_tangential = false;
    for (double v : ft) any_tangential = any_tangential || v > 0.0;
    if (any_tangential) {
      fj["tangential"] = ForceBlock(tables, ft, args.force_stats, "tangential", out, provenance);
      fj["total"] = ForceBlock(tables, ftot, args.force_stats, "total", out, provenance);
    } else {
      fj["tangential"] = nullptr;
      fj["note"] = "no tangential forces in this state (frictionless): normal = total";
    }
    j["forces"] = fj;
  }

  std::vector<char> on_chain(n, 0);
  if (args.chains) {
    const ForceChains fc = FindForceChains(p, contacts, fn, args.chain_options);
    on_chain = fc.on_chain;
    std::vector<std::vector<double>> rows, segments;
    for (std::size_t k = 0; k < fc.chains.size(); ++k) {
      const ForceChain& ch = fc.chains[k];
      rows.push_back({static_cast<double>(k), static_cast<double>(ch.grains.front()), static_cast<double>(ch.grains.size()),
                      ch.total_force, ch.mean_force});
      // Unwrapped geometry: start at the wrapped top grain, add the branch vectors followed.
      Vec3 x = p.box.Wrap(p.position[ch.grains.front()]);
      for (std::size_t s = 0; s < ch.contacts.size(); ++s) {
        const PairContact& c = contacts[ch.contacts[s]];
        const Vec3 d = (c.i == ch.grains[s]) ? Vec3(c.branch) : Vec3(-c.branch);
        const Vec3 y = x + d;
        segments.push_back({static_cast<double>(k), x(0), x(1), x(2), y(0), y(1), y(2), fn[ch.contacts[s]],
                            ch.total_force});
        x = y;
      }
    }
    tables.Csv((out / "chains.csv").string(), {"jampack analyze: percolating force chains along " + args.axis, provenance},
                  {"chain [1]", "top_grain [1]", "grains [1]", "total_force [N]", "mean_force [N]"}, rows);
    tables.Csv((out / "chain_segments.csv").string(),
                  {"jampack analyze: force-chain segments, unwrapped from the top grain", provenance},
                  {"chain [1]", "x1 [m]", "y1 [m]", "z1 [m]", "x2 [m]", "y2 [m]", "z2 [m]", "force [N]",
                   "chain_total_force [N]"},
                  segments);
    j["chains"] = {{"axis", args.axis},
                   {"count", fc.chains.size()},
                   {"top_grains", fc.top_grains},
                   {"mean_length_grains", fc.mean_length},
                   {"grain_fraction", fc.grain_fraction},
                   {"load_fraction", fc.load_fraction},
                   {"chain_grains", fc.chain_grains},
                   {"chain_contacts", fc.chain_contacts}};
  }

  const double d = 2.0 * p.MeanRadius();
  if (args.gr) {
    RadialDistributionOptions go = args.gr_options;
    const double half = p.box.Lengths().minCoeff() / 2.0 / d;
    if (!args.gr_rmax_given && go.r_max > half) go.r_max = half;
    const RadialDistribution g = ComputeRadialDistribution(p, go);
    std::vector<std::vector<double>> rows;
    for (std::size_t k = 0; k < g.r.size(); ++k) rows.push_back({g.r[k], g.r[k] / d, g.g[k], g.cumulative[k]});
    tables.Csv((out / "gr.csv").string(), {"jampack analyze: radial distribution function; d = mean diameter", provenance},
                  {"r [m]", "r_over_d [1]", "g [1]", "neighbours_within [1]"}, rows);
    auto peak = [d](const GrPeak& pk) {
      return pk.found ? nlohmann::json{{"r_m", pk.r}, {"r_over_d", pk.r / d}, {"g", pk.g}} : nlohmann::json();
    };
    j["gr"] = {{"bin_diameters", go.bin_width}, {"r_max_diameters", go.r_max}, {"mean_diameter_m", g.mean_diameter},
               {"number_density_m3", g.number_density}, {"contact_peak", peak(g.contact)},
               {"second_peak_sqrt3", peak(g.second_sqrt3)}, {"second_peak_two", peak(g.second_two)}};
  }
  if (args.sk) {
    StructureFactorOptions so = args.sk_options;
    if (args.sk_window == "cic") so.window = MassAssignment::kCic;
    else if (args.sk_window == "tsc") so.window = MassAssignment::kTsc;
    else throw Error("--sk-window '" + args.sk_window + "': use cic or tsc");
    const StructureFactor sf = ComputeStructureFactor(p, so);
    auto table = [&](const StructureFactorShells& sh, const std::string& file, const std::string& what) {
      std::vector<std::vector<double>> rows;
      for (std::size_t k = 0; k < sh.k.size(); ++k)
        rows.push_back({sh.k[k], sh.k[k] * d, sh.s[k], static_cast<double>(sh.count[k])});
      tables.Csv((out / file).string(), {"jampack analyze: structure factor, " + what + "; d = mean diameter", provenance},
                    {"k [1/m]", "k_times_d [1]", "S [1]", "vectors [1]"}, rows);
    };
    table(sf.direct, "sk_direct.csv", "exact direct sum on the reciprocal lattice");
    table(sf.fft, "sk_fft.csv", std::string("FFT on a density grid, ") + sf.window + " window deconvolved");
    j["sk"] = {{"grid", sf.grid}, {"window", sf.window}, {"fft_nyquist_1_m", sf.fft_nyquist},
               {"k_min_1_m", sf.k_min}, {"s_kmin", sf.s_kmin}, {"small_k_slope_m", sf.slope},
               {"small_k_intercept", sf.intercept}, {"fit_shells", so.fit_shells}};
    Log("analyze: S(k) FFT route on a " + std::to_string(sf.grid) + "^3 grid took " + std::to_string(sf.fft_seconds) + " s");
  }

  BondOrder bo;
  if (args.order) {
    BondOrderOptions bopt;
    bopt.cutoff_factor = args.bond_cutoff;
    bo = ComputeBondOrder(p, bopt);
    j["order"] = {{"q4", bo.q4}, {"q6", bo.q6}, {"mean_local_q4", bo.mean_local_q4},
                  {"mean_local_q6", bo.mean_local_q6}, {"bonds", bo.bonds}, {"bond_cutoff", args.bond_cutoff}};
    int zmax = 0;
    for (int d : degree) zmax = std::max(zmax, d);
    std::vector<double> all(zmax + 1, 0.0), kept(zmax + 1, 0.0);
    std::size_t n_kept = 0;
    for (std::size_t i = 0; i < n; ++i) {
      all[degree[i]] += 1.0;
      if (!rattler[i]) {
        kept[degree[i]] += 1.0;
        ++n_kept;
      }
    }
    std::vector<std::vector<double>> rows;
    nlohmann::json dist = nlohmann::json::object();
    for (int z = 0; z <= zmax; ++z) {
      rows.push_back({static_cast<double>(z), all[z], all[z] / n, kept[z], n_kept ? kept[z] / n_kept : 0.0});
      if (all[z] > 0) dist[std::to_string(z)] = all[z] / n;
    }
    tables.Csv((out / "coordination.csv").string(),
                  {"jampack analyze: contact-number distribution (force-bearing contacts)", provenance},
                  {"z [1]", "grains [1]", "fraction [1]", "nonrattler_grains [1]", "nonrattler_fraction [1]"}, rows);
    j["coordination_distribution"] = dist;
  }

  // Per-grain table (OVITO/ParaView users join it on the index).
  {
    std::vector<std::vector<double>> rows;
    for (std::size_t i = 0; i < n; ++i)
      rows.push_back({static_cast<double>(i), p.radius[i], static_cast<double>(degree[i]), static_cast<double>(rattler[i]),
                      static_cast<double>(on_chain[i]), args.order ? bo.local_q4[i] : 0.0,
                      args.order ? bo.local_q6[i] : 0.0});
    tables.Csv((out / "particles.csv").string(), {"jampack analyze: per grain (q4, q6 are 0 without --order)", provenance},
                  {"id [1]", "radius [m]", "coordination [1]", "rattler [1]", "chain [1]", "q4 [1]", "q6 [1]"}, rows);
  }

  // Per-contact table: the network and forces StateContactForces gives (numpy / pandas users
  // read it with one call; docs/formats.md).
  {
    std::vector<std::vector<double>> rows;
    rows.reserve(contacts.size());
    for (const PairContact& c : contacts)
      rows.push_back({double(c.i), double(c.j), c.branch(0), c.branch(1), c.branch(2), c.overlap, c.normal_force,
                      c.tangential(0), c.tangential(1), c.tangential(2), c.tangential.norm()});
    tables.Csv((out / "contacts.csv").string(),
               {"jampack analyze: per contact (pair i < j); branch = x_j + h shift - x_i, the nearest image, from i "
                "to j; normal force on i is -f_n branch/|branch|; tangential force on i (on j the opposite), 0 "
                "for frictionless states",
                provenance},
               {"i [1]", "j [1]", "branch_x [m]", "branch_y [m]", "branch_z [m]", "overlap [m]", "f_n [N]",
                "ft_x [N]", "ft_y [N]", "ft_z [N]", "ft_norm [N]"},
               std::move(rows));
  }

  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out)) throw Error("cannot create output directory " + dir + ": " + ec.message());
  for (const auto& write : tables.writes) write();
  WriteFileAtomic((out / "analysis.json").string(), [&](std::ostream& os) { os << j.dump(2) << "\n"; });
  return j;
}

}  // namespace jampack::app
