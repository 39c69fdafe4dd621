// The lean frictionless force loop (see force_field.h).
#include "jampack/soft/force_field.h"

#include "jampack/contact/kernels.h"
#include "jampack/core/error.h"
#include "jampack/core/morton.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace jampack {

Mat3 ForceFieldResult::Virial() const {
  Mat3 w;
  w << virial[0], virial[5], virial[4],  //
      virial[5], virial[1], virial[3],   //
      virial[4], virial[3], virial[2];
  return w;
}

namespace {

double WrapCoord(double x, double L) {
  double s = x - std::floor(x / L) * L;
  if (!(s >= 0.0) || s >= L) s = 0.0;  // rounding at the edge (and NaN, rejected earlier)
  return s;
}

}  // namespace

SoftForceField::SoftForceField(const Packing& packing, const ContactLaw& law, double skin) : law_(law) {
  std::string why;
  if (!law.IsValid(&why)) throw Error("force field: " + why);
  if (!packing.IsValid(&why)) throw Error("force field: " + why);
  if (!packing.box.IsOrthorhombic()) throw Error("force field: only orthorhombic boxes are supported");
  if (!std::isfinite(skin) || !(skin > 0.0)) {
    std::ostringstream s;
    s << "force field: skin must be finite and > 0 (got " << skin << ")";
    throw Error(s.str());
  }
  n_ = packing.size();
  if (n_ >= (std::size_t(1) << 32) - 1) throw Error("force field: too many particles (at most 2^32 - 2)");
  skin_ = skin;
  L_ = packing.box.Lengths();
  max_radius_ = n_ > 0 ? packing.MaxRadius() : 0.0;
  const double cutoff = 2.0 * max_radius_ + skin_;
  if (cutoff > 0.5 * L_.minCoeff()) {
    std::ostringstream s;
    s << "force field: search radius 2*R_max + skin = " << cutoff << " exceeds half the shortest box length "
      << 0.5 * L_.minCoeff() << " (box too small)";
    throw Error(s.str());
  }
  hertz_ = law.kind == ContactLaw::kHertz;
  if (hertz_) e_star_ = EffectiveYoungModulus(law.material);

  // Spatial order: Morton code of each grain's cell (cells about one mean diameter wide).
  const double cell = std::max(2.0 * packing.MeanRadius(), 1e-300);
  std::vector<std::uint64_t> code(n_);
  for (std::size_t i = 0; i < n_; ++i) {
    std::uint64_t c[3];
    for (int k = 0; k < 3; ++k) {
      const double w = WrapCoord(packing.position[i][k], L_[k]);
      c[k] = static_cast<std::uint64_t>(std::min(w / cell, 2097151.0));
    }
    code[i] = MortonSpread3(c[0]) | MortonSpread3(c[1]) << 1 | MortonSpread3(c[2]) << 2;
  }
  order_.resize(n_);
  std::iota(order_.begin(), order_.end(), std::size_t(0));
  std::stable_sort(order_.begin(), order_.end(), [&](std::size_t a, std::size_t b) { return code[a] < code[b]; });
  radius_.resize(n_);
  for (std::size_t k = 0; k < n_; ++k) radius_[k] = packing.radius[order_[k]];
  std::vector<double> q(3 * n_);
  Gather(packing.position, q.data());
  Rebuild(q.data());
}

void SoftForceField::Gather(const std::vector<Vec3>& position, double* q) const {
  for (std::size_t k = 0; k < n_; ++k) {
    const Vec3& x = position[order_[k]];
    q[k] = x[0];
    q[n_ + k] = x[1];
    q[2 * n_ + k] = x[2];
  }
}

void SoftForceField::Scatter(const double* q, std::vector<Vec3>* position) const {
  position->resize(n_);
  for (std::size_t k = 0; k < n_; ++k) (*position)[order_[k]] = Vec3(q[k], q[n_ + k], q[2 * n_ + k]);
}

bool SoftForceField::NeedsRebuild(const double* q) const {
  if (ref_.size() != 3 * n_) return true;
  const double limit2 = 0.25 * skin_ * skin_;
  const double *x = q, *y = q + n_, *z = q + 2 * n_;
  const double *rx = ref_.data(), *ry = rx + n_, *rz = rx + 2 * n_;
  for (std::size_t k = 0; k < n_; ++k) {
    const double dx = x[k] - rx[k], dy = y[k] - ry[k], dz = z[k] - rz[k];
    if (dx * dx + dy * dy + dz * dz > limit2) return true;
  }
  return false;
}

void SoftForceField::Rebuild(const double* q) {
  for (std::size_t k = 0; k < 3 * n_; ++k)
    if (!std::isfinite(q[k])) throw Error("force field: non-finite position");
  ref_.assign(q, q + 3 * n_);
  BuildList(q);
  ++builds_;
}

void SoftForceField::BuildList(const double* q) {
  const std::size_t n = n_;
  const double *x = q, *y = q + n, *z = q + 2 * n;
  const double cutoff = 2.0 * max_radius_ + skin_;
  int nc[3];
  bool all_pairs = false;
  for (int k = 0; k < 3; ++k) {
    nc[k] = static_cast<int>(std::floor(L_[k] / cutoff));
    nc[k] = std::min(nc[k], 1 << 20);
    if (nc[k] < 3) all_pairs = true;
  }
  start_.assign(n + 1, 0);
  pj_.clear();
  radsum_.clear();
  c0_.clear();
  c1_.clear();
  c2_.clear();
  const std::size_t reserve = n * 8;
  pj_.reserve(reserve);
  radsum_.reserve(reserve);
  c0_.reserve(reserve);
  c1_.reserve(reserve);
  c2_.reserve(reserve);

  auto consider = [&](std::size_t i, std::size_t j) {
    const double raw[3] = {x[j] - x[i], y[j] - y[i], z[j] - z[i]};
    PairImage pi;
    pi.j = static_cast<std::uint32_t>(j);
    pi.pad = 0;
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double s = -std::nearbyint(raw[k] / L_[k]);
      if (!(std::fabs(s) <= 127.0))
        throw Error("force field: a particle is more than 127 box lengths from the box (positions diverged?)");
      pi.s[k] = static_cast<std::int8_t>(s);
      const double d = raw[k] + s * L_[k];
      d2 += d * d;
    }
    const double rc = radius_[i] + radius_[j] + skin_;
    if (d2 >= rc * rc) return;
    pj_.push_back(pi);
    const double sum = radius_[i] + radius_[j];
    radsum_.push_back(sum);
    if (hertz_) {
      const double rstar = radius_[i] * radius_[j] / sum;  // EffectiveRadius
      const kernel::HertzPairConstants hk = kernel::MakeHertzConstants(e_star_, std::sqrt(rstar));
      c0_.push_back(hk.c43);
      c1_.push_back(hk.c815);
      c2_.push_back(hk.c2);
    } else {
      const kernel::HarmonicPairConstants hk = kernel::MakeHarmonicConstants(law_.epsilon, sum, law_.alpha);
      c0_.push_back(hk.inv_sigma);
      c1_.push_back(hk.cf);
      c2_.push_back(hk.ck);
    }
  };

  if (all_pairs) {
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) consider(i, j);
      start_[i + 1] = static_cast<std::uint32_t>(pj_.size());
      if (pj_.size() >= 0xffffffffULL) throw Error("force field: neighbour list too long");
    }
    return;
  }
  // Cell list (cells at least `cutoff` wide, at least 3 per direction: 27 distinct neighbours).
  const std::size_t ncell = std::size_t(nc[0]) * nc[1] * nc[2];
  std::vector<std::uint32_t> cell_of(n), count(ncell + 1, 0), members(n);
  int ci[3];
  for (std::size_t i = 0; i < n; ++i) {
    const double w[3] = {WrapCoord(x[i], L_[0]), WrapCoord(y[i], L_[1]), WrapCoord(z[i], L_[2])};
    for (int k = 0; k < 3; ++k) ci[k] = std::min(nc[k] - 1, static_cast<int>(w[k] / L_[k] * nc[k]));
    const std::size_t c = (std::size_t(ci[2]) * nc[1] + ci[1]) * nc[0] + ci[0];
    cell_of[i] = static_cast<std::uint32_t>(c);
    ++count[c + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) count[c + 1] += count[c];
  {
    std::vector<std::uint32_t> fill(count.begin(), count.end() - 1);
    for (std::size_t i = 0; i < n; ++i) members[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
  }
  std::vector<std::uint32_t> row;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t c = cell_of[i];
    const int cx = static_cast<int>(c % nc[0]), cy = static_cast<int>((c / nc[0]) % nc[1]),
              cz = static_cast<int>(c / (std::size_t(nc[0]) * nc[1]));
    row.clear();
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int ax = (cx + dx + nc[0]) % nc[0], ay = (cy + dy + nc[1]) % nc[1], az = (cz + dz + nc[2]) % nc[2];
          const std::size_t nb = (std::size_t(az) * nc[1] + ay) * nc[0] + ax;
          for (std::uint32_t m = count[nb]; m < count[nb + 1]; ++m)
            if (members[m] > i) row.push_back(members[m]);
        }
    std::sort(row.begin(), row.end());
    for (std::uint32_t j : row) consider(i, j);
    if (pj_.size() >= 0xffffffffULL) throw Error("force field: neighbour list too long");
    start_[i + 1] = static_cast<std::uint32_t>(pj_.size());
  }
}

// Pairs are evaluated in blocks of kBlock contacts, in stages: (1) branch vector and distance
// of each listed pair, the contacts kept; (2) the law's terms, two contacts at a time with SSE2
// (packed sqrt and division are the same correctly rounded operations as the scalar ones, so
// the bits equal a straight scalar evaluation); (3) the sums, in pair order. The latency chains
// of consecutive contacts (sqrt -> sqrt -> division) then overlap.
void SoftForceField::Evaluate(const double* q, double* f, ForceFieldResult* out, double* diag) const {
  const std::size_t n = n_;
  const double *x = q, *y = q + n, *z = q + 2 * n;
  double *fx = f, *fy = f + n, *fz = f + 2 * n;
  std::fill(f, f + 3 * n, 0.0);
  if (diag) std::fill(diag, diag + n, 0.0);
  const double Lx = L_[0], Ly = L_[1], Lz = L_[2];
  double energy = 0.0, wxx = 0.0, wyy = 0.0, wzz = 0.0, wyz = 0.0, wxz = 0.0, wxy = 0.0;
  double sum_fn = 0.0, kmax = 0.0, ovmax = 0.0, sum_ov = 0.0;
  std::size_t contacts = 0;
  const PairImage* pj = pj_.data();
  const double *rs = radsum_.data(), *c0 = c0_.data(), *c1 = c1_.data(), *c2 = c2_.data();
  const bool hertz = hertz_;
  const double alpha = law_.alpha, ce = law_.epsilon / law_.alpha;

  constexpr int kBlock = 64;
  alignas(16) double bdx[kBlock + 1], bdy[kBlock + 1], bdz[kBlock + 1], br2[kBlock + 1];
  alignas(16) double brs[kBlock + 1], bc0[kBlock + 1], bc1[kBlock + 1], bc2[kBlock + 1];
  alignas(16) double bfr[kBlock + 1], bU[kBlock + 1], bk[kBlock + 1], bF[kBlock + 1], bdel[kBlock + 1];
  std::uint32_t bi[kBlock], bj[kBlock];
  int cnt = 0;

  auto flush = [&]() {
    if (cnt == 0) return;
    if (hertz) {
      if (cnt & 1) {  // pad to an even count with a copy of the last contact (result unused)
        br2[cnt] = br2[cnt - 1];
        brs[cnt] = brs[cnt - 1];
        bc0[cnt] = bc0[cnt - 1];
        bc1[cnt] = bc1[cnt - 1];
        bc2[cnt] = bc2[cnt - 1];
      }
#if defined(__SSE2__)
      for (int t = 0; t < cnt; t += 2) {
        const __m128d r = _mm_sqrt_pd(_mm_load_pd(br2 + t));
        const __m128d delta = _mm_sub_pd(_mm_load_pd(brs + t), r);
        const __m128d sd = _mm_sqrt_pd(delta);
        const __m128d F = kernel::HertzForce(_mm_load_pd(bc0 + t), delta, sd);
        _mm_store_pd(bF + t, F);
        _mm_store_pd(bU + t, kernel::HertzEnergy(_mm_load_pd(bc1 + t), delta, sd));
        _mm_store_pd(bk + t, kernel::HertzStiffness(_mm_load_pd(bc2 + t), sd));
        _mm_store_pd(bfr + t, _mm_div_pd(F, r));
        _mm_store_pd(bdel + t, delta);
      }
#else
      for (int t = 0; t < cnt; ++t) {
        const double r = std::sqrt(br2[t]);
        const double delta = brs[t] - r;
        const double sd = std::sqrt(delta);
        bF[t] = kernel::HertzForce(bc0[t], delta, sd);
        bU[t] = kernel::HertzEnergy(bc1[t], delta, sd);
        bk[t] = kernel::HertzStiffness(bc2[t], sd);
        bfr[t] = bF[t] / r;
        bdel[t] = delta;
      }
#endif
    } else {
      for (int t = 0; t < cnt; ++t) {
        const double r = std::sqrt(br2[t]);
        const double delta = brs[t] - r;
        const double xo = delta * bc0[t];
        const double xa2 = kernel::HarmonicXa2(xo, alpha);
        bF[t] = kernel::HarmonicForce(bc1[t], xa2, xo);
        bU[t] = kernel::HarmonicEnergy(ce, xa2, xo);
        bk[t] = kernel::HarmonicStiffness(bc2[t], xa2);
        bfr[t] = bF[t] / r;
        bdel[t] = delta;
      }
    }
    for (int t = 0; t < cnt; ++t) {
      const std::uint32_t i = bi[t], j = bj[t];
      const double fr = bfr[t];
      const double dx = bdx[t], dy = bdy[t], dz = bdz[t];
      const double gx = fr * dx, gy = fr * dy, gz = fr * dz;  // force on j from i
      fx[i] -= gx;
      fy[i] -= gy;
      fz[i] -= gz;
      fx[j] += gx;
      fy[j] += gy;
      fz[j] += gz;
      energy += bU[t];
      wxx += gx * dx;
      wyy += gy * dy;
      wzz += gz * dz;
      wyz += gy * dz;
      wxz += gx * dz;
      wxy += gx * dy;
      sum_fn += bF[t];
      sum_ov += bdel[t];
      kmax = std::max(kmax, bk[t]);
      ovmax = std::max(ovmax, bdel[t] / (0.5 * brs[t]));
      if (diag) {
        diag[i] += bk[t];
        diag[j] += bk[t];
      }
    }
    contacts += static_cast<std::size_t>(cnt);
    cnt = 0;
  };

  for (std::size_t i = 0; i < n; ++i) {
    const double xi = x[i], yi = y[i], zi = z[i];
    const std::uint32_t p1 = start_[i + 1];
    for (std::uint32_t p = start_[i]; p < p1; ++p) {
      const PairImage im = pj[p];
      const std::uint32_t j = im.j;
      const double dx = x[j] - xi + im.s[0] * Lx;
      const double dy = y[j] - yi + im.s[1] * Ly;
      const double dz = z[j] - zi + im.s[2] * Lz;
      const double r2 = dx * dx + dy * dy + dz * dz;
      const double sum = rs[p];
      if (r2 >= sum * sum) continue;
      bdx[cnt] = dx;
      bdy[cnt] = dy;
      bdz[cnt] = dz;
      br2[cnt] = r2;
      brs[cnt] = sum;
      bc0[cnt] = c0[p];
      bc1[cnt] = c1[p];
      bc2[cnt] = c2[p];
      bi[cnt] = static_cast<std::uint32_t>(i);
      bj[cnt] = j;
      if (++cnt == kBlock) flush();
    }
  }
  flush();
  out->energy = energy;
  out->virial[0] = wxx;
  out->virial[1] = wyy;
  out->virial[2] = wzz;
  out->virial[3] = wyz;
  out->virial[4] = wxz;
  out->virial[5] = wxy;
  out->contacts = contacts;
  out->sum_normal_force = sum_fn;
  out->max_stiffness = kmax;
  out->max_overlap = ovmax;
  out->sum_overlap = sum_ov;
}

}  // namespace jampack
