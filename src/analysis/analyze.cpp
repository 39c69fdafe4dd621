#include "jampack/analysis/analyze.h"

#include "jampack/analysis/bond_order.h"
#include "jampack/analysis/contact_forces.h"
#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/stiffness/moduli.h"

#include <algorithm>
#include <cmath>

namespace jampack {
namespace {

const char* AxisName(int axis) { return axis == 0 ? "x" : axis == 1 ? "y" : "z"; }
const char* WindowName(MassAssignment w) { return w == MassAssignment::kTsc ? "tsc" : "cic"; }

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

AnalysisTable Histogram(const ForceHistogram& h, const std::string& file, const std::string& what) {
  AnalysisTable t{file, "jampack analyze: " + what + "; x = f/<f>, P normalised over all contacts",
                  {"x_lo [1]", "x_hi [1]", "x [1]", "P [1]", "count [1]"}, {}};
  for (std::size_t k = 0; k < h.count.size(); ++k)
    t.rows.push_back({h.lo[k], h.hi[k], h.centre[k], h.density[k], static_cast<double>(h.count[k])});
  return t;
}

// Statistics of one kind of force: the JSON block and its two histogram tables.
nlohmann::json ForceBlock(std::vector<AnalysisTable>& tables, const std::vector<double>& f,
                          const ForceStatisticsOptions& o, const std::string& kind) {
  const ForceStatistics st = ComputeForceStatistics(f, o);
  tables.push_back(Histogram(st.linear, "forces_" + kind + "_linear.csv", kind + " forces, linear bins"));
  tables.push_back(Histogram(st.log, "forces_" + kind + "_log.csv", kind + " forces, logarithmic bins"));
  return {{"contacts", st.m},
          {"mean_n", st.mean},
          {"max_n", st.max},
          {"f2_over_f_squared", st.ratio},
          {"participation", st.participation},
          {"exponential_tail", FitJson(st.exponential, false)},
          {"gaussian", FitJson(st.gaussian, true)},
          {"better_fit", st.BetterFit()}};
}

}  // namespace

bool AnalysisOptions::IsValid(std::string* why) const {
  if (!force_stats.IsValid(why) || !chain_options.IsValid(why)) return false;
  if (!std::isfinite(bond_cutoff) || !(bond_cutoff > 0.0)) {
    if (why) *why = "analysis: bond cutoff must be finite and > 0 (got " + std::to_string(bond_cutoff) + ")";
    return false;
  }
  return true;
}

nlohmann::json ToJson(const AnalysisOptions& o) {
  return {{"forces", o.forces},
          {"chains", o.chains},
          {"gr", o.gr},
          {"sk", o.sk},
          {"order", o.order},
          {"axis", AxisName(o.chain_options.axis)},
          {"layer_diameters", o.chain_options.layer},
          {"bins", o.force_stats.linear_bins},
          {"fmax", o.force_stats.linear_max},
          {"log_bins", o.force_stats.log_bins},
          {"tail_from", o.force_stats.tail_from},
          {"bond_cutoff", o.bond_cutoff},
          {"gr_bin_diameters", o.gr_options.bin_width},
          {"gr_rmax_diameters", o.gr_options.r_max},
          {"sk_grid", o.sk_options.grid},
          {"sk_kmax", o.sk_options.k_max},
          {"sk_window", WindowName(o.sk_options.window)}};
}

AnalysisResult AnalyzeState(const State& state, const ContactLaw& law, const AnalysisOptions& options) {
  AnalysisOptions o = options;
  const bool everything = !o.AnySelected();
  if (everything) o.forces = o.chains = o.gr = o.sk = o.order = true;
  std::string why;
  if (!o.IsValid(&why)) throw Error(why);
  if (!state.packing.IsValid(&why)) throw Error(why);
  const Packing& p = state.packing;
  const std::size_t n = p.size();

  AnalysisResult out;
  std::vector<AnalysisTable>& tables = out.tables;
  nlohmann::json& j = out.summary;
  j["options"] = ToJson(o);

  const std::vector<PairContact> contacts = StateContactForces(state, law);
  bool soft = false;
  for (const PairContact& c : contacts) soft = soft || c.normal_force > 0.0;
  if (!soft) {
    if (!everything && (o.forces || o.chains))
      throw Error("no contact forces under the " + law.Describe() +
                  " law (a hard-sphere state without overlaps; compress it first, e.g. jampack compress --pressure)");
    o.forces = o.chains = false;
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

  if (o.forces) {
    nlohmann::json fj;
    fj["normal"] = ForceBlock(tables, fn, o.force_stats, "normal");
    // Tangential forces exist only in states that carry them (frictional stages, imports).
    std::vector<double> ft, ftot;
    for (const Contact& c : state.contacts) {
      ft.push_back(c.tangential.norm());
      ftot.push_back(std::hypot(c.normal_force, c.tangential.norm()));
    }
    bool any_tangential = false;
    for (double v : ft) any_tangential = any_tangential || v > 0.0;
    if (any_tangential) {
      fj["tangential"] = ForceBlock(tables, ft, o.force_stats, "tangential");
      fj["total"] = ForceBlock(tables, ftot, o.force_stats, "total");
    } else {
      fj["tangential"] = nullptr;
      fj["note"] = "no tangential forces in this state (frictionless): normal = total";
    }
    j["forces"] = fj;
  }

  std::vector<char> on_chain(n, 0);
  if (o.chains) {
    const ForceChains fc = FindForceChains(p, contacts, fn, o.chain_options);
    on_chain = fc.on_chain;
    AnalysisTable chains{"chains.csv",
                         std::string("jampack analyze: percolating force chains along ") + AxisName(o.chain_options.axis),
                         {"chain [1]", "top_grain [1]", "grains [1]", "total_force [N]", "mean_force [N]"},
                         {}};
    AnalysisTable segments{"chain_segments.csv", "jampack analyze: force-chain segments, unwrapped from the top grain",
                           {"chain [1]", "x1 [m]", "y1 [m]", "z1 [m]", "x2 [m]", "y2 [m]", "z2 [m]", "force [N]",
                            "chain_total_force [N]"},
                           {}};
    for (std::size_t k = 0; k < fc.chains.size(); ++k) {
      const ForceChain& ch = fc.chains[k];
      chains.rows.push_back({static_cast<double>(k), static_cast<double>(ch.grains.front()),
                             static_cast<double>(ch.grains.size()), ch.total_force, ch.mean_force});
      // Unwrapped geometry: start at the wrapped top grain, add the branch vectors followed.
      Vec3 x = p.box.Wrap(p.position[ch.grains.front()]);
      for (std::size_t s = 0; s < ch.contacts.size(); ++s) {
        const PairContact& c = contacts[ch.contacts[s]];
        const Vec3 d = (c.i == ch.grains[s]) ? Vec3(c.branch) : Vec3(-c.branch);
        const Vec3 y = x + d;
        segments.rows.push_back({static_cast<double>(k), x(0), x(1), x(2), y(0), y(1), y(2), fn[ch.contacts[s]],
                                 ch.total_force});
        x = y;
      }
    }
    tables.push_back(std::move(chains));
    tables.push_back(std::move(segments));
    j["chains"] = {{"axis", AxisName(o.chain_options.axis)},
                   {"count", fc.chains.size()},
                   {"top_grains", fc.top_grains},
                   {"mean_length_grains", fc.mean_length},
                   {"grain_fraction", fc.grain_fraction},
                   {"load_fraction", fc.load_fraction},
                   {"chain_grains", fc.chain_grains},
                   {"chain_contacts", fc.chain_contacts}};
  }

  const double d = 2.0 * p.MeanRadius();
  if (o.gr) {
    RadialDistributionOptions go = o.gr_options;
    const double half = p.box.Lengths().minCoeff() / 2.0 / d;
    if (!o.gr_rmax_given && go.r_max > half) go.r_max = half;
    const RadialDistribution g = ComputeRadialDistribution(p, go);
    AnalysisTable t{"gr.csv", "jampack analyze: radial distribution function; d = mean diameter",
                    {"r [m]", "r_over_d [1]", "g [1]", "neighbours_within [1]"}, {}};
    for (std::size_t k = 0; k < g.r.size(); ++k) t.rows.push_back({g.r[k], g.r[k] / d, g.g[k], g.cumulative[k]});
    tables.push_back(std::move(t));
    auto peak = [d](const GrPeak& pk) {
      return pk.found ? nlohmann::json{{"r_m", pk.r}, {"r_over_d", pk.r / d}, {"g", pk.g}} : nlohmann::json();
    };
    j["gr"] = {{"bin_diameters", go.bin_width}, {"r_max_diameters", go.r_max}, {"mean_diameter_m", g.mean_diameter},
               {"number_density_m3", g.number_density}, {"contact_peak", peak(g.contact)},
               {"second_peak_sqrt3", peak(g.second_sqrt3)}, {"second_peak_two", peak(g.second_two)}};
  }
  if (o.sk) {
    const StructureFactorOptions& so = o.sk_options;
    const StructureFactor sf = ComputeStructureFactor(p, so);
    auto table = [&](const StructureFactorShells& sh, const std::string& file, const std::string& what) {
      AnalysisTable t{file, "jampack analyze: structure factor, " + what + "; d = mean diameter",
                      {"k [1/m]", "k_times_d [1]", "S [1]", "vectors [1]"}, {}};
      for (std::size_t k = 0; k < sh.k.size(); ++k)
        t.rows.push_back({sh.k[k], sh.k[k] * d, sh.s[k], static_cast<double>(sh.count[k])});
      tables.push_back(std::move(t));
    };
    table(sf.direct, "sk_direct.csv", "exact direct sum on the reciprocal lattice");
    table(sf.fft, "sk_fft.csv", std::string("FFT on a density grid, ") + sf.window + " window deconvolved");
    j["sk"] = {{"grid", sf.grid}, {"window", sf.window}, {"fft_nyquist_1_m", sf.fft_nyquist},
               {"k_min_1_m", sf.k_min}, {"s_kmin", sf.s_kmin}, {"small_k_slope_m", sf.slope},
               {"small_k_intercept", sf.intercept}, {"fit_shells", so.fit_shells}};
    out.sk_fft_seconds = sf.fft_seconds;
  }

  BondOrder bo;
  if (o.order) {
    BondOrderOptions bopt;
    bopt.cutoff_factor = o.bond_cutoff;
    bo = ComputeBondOrder(p, bopt);
    j["order"] = {{"q4", bo.q4}, {"q6", bo.q6}, {"mean_local_q4", bo.mean_local_q4},
                  {"mean_local_q6", bo.mean_local_q6}, {"bonds", bo.bonds}, {"bond_cutoff", o.bond_cutoff}};
    int zmax = 0;
    for (int z : degree) zmax = std::max(zmax, z);
    std::vector<double> all(zmax + 1, 0.0), kept(zmax + 1, 0.0);
    std::size_t n_kept = 0;
    for (std::size_t i = 0; i < n; ++i) {
      all[degree[i]] += 1.0;
      if (!rattler[i]) {
        kept[degree[i]] += 1.0;
        ++n_kept;
      }
    }
    AnalysisTable t{"coordination.csv", "jampack analyze: contact-number distribution (force-bearing contacts)",
                    {"z [1]", "grains [1]", "fraction [1]", "nonrattler_grains [1]", "nonrattler_fraction [1]"},
                    {}};
    nlohmann::json dist = nlohmann::json::object();
    for (int z = 0; z <= zmax; ++z) {
      t.rows.push_back({static_cast<double>(z), all[z], all[z] / n, kept[z], n_kept ? kept[z] / n_kept : 0.0});
      if (all[z] > 0) dist[std::to_string(z)] = all[z] / n;
    }
    tables.push_back(std::move(t));
    j["coordination_distribution"] = dist;
  }

  // Per-grain table (OVITO/ParaView users join it on the index).
  {
    AnalysisTable t{"particles.csv", "jampack analyze: per grain (q4, q6 are 0 without --order)",
                    {"id [1]", "radius [m]", "coordination [1]", "rattler [1]", "chain [1]", "q4 [1]", "q6 [1]"},
                    {}};
    for (std::size_t i = 0; i < n; ++i)
      t.rows.push_back({static_cast<double>(i), p.radius[i], static_cast<double>(degree[i]),
                        static_cast<double>(rattler[i]), static_cast<double>(on_chain[i]),
                        o.order ? bo.local_q4[i] : 0.0, o.order ? bo.local_q6[i] : 0.0});
    tables.push_back(std::move(t));
  }

  // Per-contact table: the network and forces StateContactForces gives (docs/formats.md).
  {
    AnalysisTable t{"contacts.csv",
                    "jampack analyze: per contact (pair i < j); branch = x_j + h shift - x_i, the nearest image, "
                    "from i to j; normal force on i is -f_n branch/|branch|; tangential force on i (on j the "
                    "opposite), 0 for frictionless states",
                    {"i [1]", "j [1]", "branch_x [m]", "branch_y [m]", "branch_z [m]", "overlap [m]", "f_n [N]",
                     "ft_x [N]", "ft_y [N]", "ft_z [N]", "ft_norm [N]"},
                    {}};
    t.rows.reserve(contacts.size());
    for (const PairContact& c : contacts)
      t.rows.push_back({double(c.i), double(c.j), c.branch(0), c.branch(1), c.branch(2), c.overlap, c.normal_force,
                        c.tangential(0), c.tangential(1), c.tangential(2), c.tangential.norm()});
    tables.push_back(std::move(t));
  }
  return out;
}

}  // namespace jampack
