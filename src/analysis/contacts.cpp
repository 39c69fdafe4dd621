#include "jampack/analysis/contacts.h"

#include "jampack/core/cell_list.h"
#include "jampack/core/error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

namespace jampack {

bool ContactNetworkOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!std::isfinite(gap_tolerance) || !(gap_tolerance >= 0.0)) {
    std::ostringstream s;
    s << "contact gap tolerance must be finite and >= 0 (got " << gap_tolerance << ")";
    return fail(s.str());
  }
  if (min_contacts < 0) {
    std::ostringstream s;
    s << "rattler threshold (minimum contacts) must be >= 0 (got " << min_contacts << ")";
    return fail(s.str());
  }
  if (cell_strains != 0 && cell_strains != kCellShapeStrains) {
    std::ostringstream s;
    s << "cell strains must be 0 (fixed cell) or " << kCellShapeStrains << " (shape relaxed) (got " << cell_strains << ")";
    return fail(s.str());
  }
  return true;
}

long IsostaticExcess(std::size_t contacts_nonrattler, std::size_t n_nonrattlers, int cell_strains) {
  if (n_nonrattlers == 0) return 0;
  return static_cast<long>(contacts_nonrattler) - (3 * (static_cast<long>(n_nonrattlers) - 1) + 1 + cell_strains);
}

namespace {
void CheckPacking(const Packing& packing, const char* who) {
  std::string why;
  if (!packing.IsValid(&why)) throw Error(std::string(who) + ": " + why);
}
}  // namespace

ContactNetwork FindContacts(const Packing& packing, const ContactNetworkOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error("contacts: " + why);
  CheckPacking(packing, "contacts");
  const std::size_t n = packing.size();
  const double tol = options.gap_tolerance;
  // Any contact has r < (R_i+R_j)(1+tol) <= 2 R_max (1+tol); widen slightly against rounding.
  const double cutoff = 2.0 * packing.MaxRadius() * (1.0 + tol) * (1.0 + 1e-12);

  struct Found {
    std::size_t i, j;
    double gap;
  };
  std::vector<Found> found;
  CellList cells(packing.box, packing.position, cutoff);
  cells.ForEachPair([&](std::size_t i, std::size_t j, const Vec3& d) {
    const double sum = packing.radius[i] + packing.radius[j];
    const double gap = d.norm() - sum;
    if (gap < tol * sum) found.push_back({i, j, gap / sum});
  });
  // Deterministic order independent of the cell traversal.
  std::sort(found.begin(), found.end(), [](const Found& a, const Found& b) {
    return a.i != b.i ? a.i < b.i : a.j < b.j;
  });

  ContactNetwork net;
  net.pairs.reserve(found.size());
  net.gap.reserve(found.size());
  net.degree.assign(n, 0);
  for (const Found& f : found) {
    net.pairs.emplace_back(f.i, f.j);
    net.gap.push_back(f.gap);
    ++net.degree[f.i];
    ++net.degree[f.j];
  }

  net.rattler = RecursiveRattlers(n, net.pairs, options.min_contacts);
  net.n_rattlers = static_cast<std::size_t>(std::count(net.rattler.begin(), net.rattler.end(), char(1)));
  net.n_nonrattlers = n - net.n_rattlers;
  std::size_t nc = 0;
  for (const auto& p : net.pairs)
    if (!net.rattler[p.first] && !net.rattler[p.second]) ++nc;
  net.contacts_nonrattler = nc;
  net.z_mean = 2.0 * static_cast<double>(net.pairs.size()) / static_cast<double>(n);
  net.rattler_fraction = static_cast<double>(net.n_rattlers) / static_cast<double>(n);
  if (net.n_nonrattlers > 0) {
    const long np = static_cast<long>(net.n_nonrattlers);
    net.z_nonrattler = 2.0 * static_cast<double>(nc) / static_cast<double>(np);
    net.isostatic_excess = IsostaticExcess(nc, net.n_nonrattlers, options.cell_strains);
  } else {
    net.z_nonrattler = 0.0;
    net.isostatic_excess = 0;
  }
  return net;
}

std::vector<char> RecursiveRattlers(std::size_t n, const std::vector<std::pair<std::size_t, std::size_t>>& pairs,
                                    int min_contacts) {
  if (min_contacts < 0) throw Error("rattlers: minimum contacts must be >= 0");
  std::vector<int> degree(n, 0);
  for (const auto& p : pairs) {
    if (p.first >= n || p.second >= n) {
      std::ostringstream s;
      s << "rattlers: contact (" << p.first << ", " << p.second << ") names a particle >= n = " << n;
      throw Error(s.str());
    }
    ++degree[p.first];
    ++degree[p.second];
  }
  // Adjacency in CSR form.
  std::vector<std::size_t> start(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) start[i + 1] = start[i] + static_cast<std::size_t>(degree[i]);
  std::vector<std::size_t> adj(start[n]);
  {
    std::vector<std::size_t> fill(start.begin(), start.end() - 1);
    for (const auto& p : pairs) {
      adj[fill[p.first]++] = p.second;
      adj[fill[p.second]++] = p.first;
    }
  }
  // Each particle enters the queue at most once.
  std::vector<char> rattler(n, 0);
  std::vector<int> live(degree);
  std::vector<std::size_t> queue;
  queue.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    if (live[i] < min_contacts) {
      rattler[i] = 1;
      queue.push_back(i);
    }
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const std::size_t r = queue[q];
    for (std::size_t k = start[r]; k < start[r + 1]; ++k) {
      const std::size_t j = adj[k];
      if (rattler[j]) continue;
      if (--live[j] < min_contacts) {
        rattler[j] = 1;
        queue.push_back(j);
      }
    }
  }
  return rattler;
}

GapReport MinimumGap(const Packing& packing) {
  CheckPacking(packing, "minimum gap");
  GapReport rep;
  rep.min_relative_gap = std::numeric_limits<double>::infinity();
  const double cutoff = 2.0 * packing.MaxRadius() * 1.5;
  CellList cells(packing.box, packing.position, cutoff);
  cells.ForEachPair([&](std::size_t i, std::size_t j, const Vec3& d) {
    const double sum = packing.radius[i] + packing.radius[j];
    const double g = (d.norm() - sum) / sum;
    // Ties: keep the lexicographically smallest pair so the answer does not depend on traversal.
    if (g < rep.min_relative_gap ||
        (g == rep.min_relative_gap && (i < rep.i || (i == rep.i && j < rep.j)))) {
      rep.min_relative_gap = g;
      rep.i = i;
      rep.j = j;
    }
  });
  return rep;
}

}  // namespace jampack
