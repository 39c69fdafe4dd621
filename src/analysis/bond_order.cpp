#include "jampack/analysis/bond_order.h"

#include "jampack/core/cell_list.h"
#include "jampack/core/error.h"

#include <cmath>
#include <complex>
#include <sstream>

namespace jampack {
namespace {

constexpr int kL4 = 4, kL6 = 6;
// Accumulators for Sum_bonds Y_lm, m = 0..l (negative m follow from |Q_l,-m| = |Q_lm|).
struct Harmonics {
  std::complex<double> y4[kL4 + 1];
  std::complex<double> y6[kL6 + 1];
};

// Y_lm(theta, phi) = sph_legendre(l, m, theta) e^{i m phi} for m = 0..l, added to acc.
void AddHarmonics(int l, double theta, double phi, std::complex<double>* acc) {
  for (int m = 0; m <= l; ++m)
    acc[m] += std::sph_legendre(static_cast<unsigned>(l), static_cast<unsigned>(m), theta) *
              std::polar(1.0, m * phi);
}

// sqrt(4pi/(2l+1) Sum_{m=-l..l} |S_lm / count|^2) using |S_l,-m| = |S_lm|.
double Invariant(int l, const std::complex<double>* s, double count) {
  double sum = std::norm(s[0]);
  for (int m = 1; m <= l; ++m) sum += 2.0 * std::norm(s[m]);
  return std::sqrt(4.0 * M_PI / (2.0 * l + 1.0) * sum) / count;
}

}  // namespace

BondOrder ComputeBondOrder(const Packing& packing, const BondOrderOptions& options) {
  if (!std::isfinite(options.cutoff_factor) || !(options.cutoff_factor > 0.0)) {
    std::ostringstream s;
    s << "bond order: cutoff factor must be finite and > 0 (got " << options.cutoff_factor << ")";
    throw Error(s.str());
  }
  std::string why;
  if (!packing.IsValid(&why)) throw Error("bond order: " + why);

  const std::size_t n = packing.size();
  const double f = options.cutoff_factor;
  const double cutoff = f * 2.0 * packing.MaxRadius() * (1.0 + 1e-12);
  std::vector<Harmonics> local(n);
  std::vector<std::size_t> nb(n, 0);
  Harmonics global;

  BondOrder out;
  CellList cells(packing.box, packing.position, cutoff);
  cells.ForEachPair([&](std::size_t i, std::size_t j, const Vec3& d) {
    const double r = d.norm();
    if (!(r < f * (packing.radius[i] + packing.radius[j])) || r == 0.0) return;
    // Each bond once, direction i -> j. For even l, Y_lm(-d) = Y_lm(d): the bond adds the same
    // harmonics to both ends, and counting it once or once per direction gives the same Q_l.
    const double theta = std::acos(std::max(-1.0, std::min(1.0, d[2] / r)));
    const double phi = std::atan2(d[1], d[0]);
    Harmonics h;
    AddHarmonics(kL4, theta, phi, h.y4);
    AddHarmonics(kL6, theta, phi, h.y6);
    for (int m = 0; m <= kL4; ++m) {
      local[i].y4[m] += h.y4[m];
      local[j].y4[m] += h.y4[m];
      global.y4[m] += h.y4[m];
    }
    for (int m = 0; m <= kL6; ++m) {
      local[i].y6[m] += h.y6[m];
      local[j].y6[m] += h.y6[m];
      global.y6[m] += h.y6[m];
    }
    ++nb[i];
    ++nb[j];
    ++out.bonds;
  });

  out.local_q4.assign(n, 0.0);
  out.local_q6.assign(n, 0.0);
  std::size_t bonded = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (nb[i] == 0) continue;
    out.local_q4[i] = Invariant(kL4, local[i].y4, static_cast<double>(nb[i]));
    out.local_q6[i] = Invariant(kL6, local[i].y6, static_cast<double>(nb[i]));
    out.mean_local_q4 += out.local_q4[i];
    out.mean_local_q6 += out.local_q6[i];
    ++bonded;
  }
  // Means over particles that have at least one bond (unbonded particles have no q_l).
  if (bonded > 0) {
    out.mean_local_q4 /= static_cast<double>(bonded);
    out.mean_local_q6 /= static_cast<double>(bonded);
  }
  if (out.bonds > 0) {
    out.q4 = Invariant(kL4, global.y4, static_cast<double>(out.bonds));
    out.q6 = Invariant(kL6, global.y6, static_cast<double>(out.bonds));
  }
  return out;
}

}  // namespace jampack
