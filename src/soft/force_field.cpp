// The lean frictionless force loop (see force_field.h).
#include "jampack/soft/force_field.h"

#include "jampack/contact/kernels.h"
#include "jampack/core/error.h"
#include "jampack/core/morton.h"
#include "jampack/core/team.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numeric>
#include <type_traits>
#include <sstream>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define JAMPACK_HAVE_WIDE_TERMS 1  // HertzTermsWide below
#endif

#include "vector_ops.h"  // vec::detail::wide: the CPU has AVX2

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

SoftForceField::~SoftForceField() = default;

namespace {
std::atomic<bool> allow_pair_classes{true};
}  // namespace

bool SoftForceField::AllowPairClasses(bool on) { return allow_pair_classes.exchange(on); }
SoftForceField::SoftForceField(SoftForceField&&) noexcept = default;
SoftForceField& SoftForceField::operator=(SoftForceField&&) noexcept = default;

SoftForceField::SoftForceField(const Packing& packing, const ContactLaw& law, double skin, int threads)
    : law_(law) {
  std::string why;
  if (threads < 1 || threads > 256) {
    std::ostringstream s;
    s << "force field: threads must be in [1, 256] (got " << threads << ")";
    throw Error(s.str());
  }
  if (!law.IsValid(&why)) throw Error("force field: " + why);
  if (!packing.IsValid(&why)) throw Error("force field: " + why);
  if (!packing.box.IsUpperTriangular())
    throw Error("force field: the cell matrix must be upper triangular (LAMMPS's triclinic convention)");
  if (!std::isfinite(skin) || !(skin > 0.0)) {
    std::ostringstream s;
    s << "force field: skin must be finite and > 0 (got " << skin << ")";
    throw Error(s.str());
  }
  n_ = packing.size();
  if (n_ >= (std::size_t(1) << 32) - 1) throw Error("force field: too many particles (at most 2^32 - 2)");
  skin_ = base_skin_ = skin;
  const Mat3& h = packing.box.h();
  L_ = Vec3(h(0, 0), h(1, 1), h(2, 2));
  tilt_ = Vec3(h(0, 1), h(0, 2), h(1, 2));
  max_radius_ = n_ > 0 ? packing.MaxRadius() : 0.0;
  CheckBox(L_, tilt_);
  hertz_ = law.kind == ContactLaw::kHertz;
  if (hertz_) e_star_ = EffectiveYoungModulus(law.material);

  // Spatial order: Morton code of each grain's cell (cells about one mean diameter wide).
  const double cell = std::max(2.0 * packing.MeanRadius(), 1e-300);
  std::vector<std::uint64_t> code(n_);
  for (std::size_t i = 0; i < n_; ++i) {
    std::uint64_t c[3];
    const Vec3 xi = tilted() ? packing.box.Wrap(packing.position[i]) : packing.position[i];
    for (int k = 0; k < 3; ++k) {
      const double w = WrapCoord(xi[k], L_[k]);
      c[k] = static_cast<std::uint64_t>(std::min(w / cell, 2097151.0));
    }
    code[i] = MortonSpread3(c[0]) | MortonSpread3(c[1]) << 1 | MortonSpread3(c[2]) << 2;
  }
  order_.resize(n_);
  std::iota(order_.begin(), order_.end(), std::size_t(0));
  std::stable_sort(order_.begin(), order_.end(), [&](std::size_t a, std::size_t b) { return code[a] < code[b]; });
  radius_.resize(n_);
  for (std::size_t k = 0; k < n_; ++k) radius_[k] = packing.radius[order_[k]];
  {  // pair classes when the radii take at most kMaxRadii values (a scan that stops at one more)
    std::vector<double> distinct;
    for (std::size_t k = 0; k < n_ && distinct.size() <= kMaxRadii; ++k)
      if (std::find(distinct.begin(), distinct.end(), radius_[k]) == distinct.end()) distinct.push_back(radius_[k]);
    std::sort(distinct.begin(), distinct.end());
    classes_ = allow_pair_classes && !distinct.empty() && distinct.size() <= kMaxRadii;
    if (classes_) {
      radii_ = distinct.size();
      species_.resize(n_);
      for (std::size_t k = 0; k < n_; ++k)
        species_[k] = static_cast<std::uint8_t>(std::lower_bound(distinct.begin(), distinct.end(), radius_[k]) -
                                                distinct.begin());
      for (std::size_t a = 0; a < radii_; ++a)
        for (std::size_t b = 0; b < radii_; ++b) AppendPairConstants(distinct[a], distinct[b]);
    }
  }
  threads_ = threads;
  if (threads > 1) {
    team_ = std::make_unique<Team>(threads);
    csums_.resize(team_->size());
    cterms_.resize(team_->size());
  }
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
  if (ref_.size() != 3 * n_ || stale_) return true;
  if (skin_ > base_skin_ && evals_since_build_ >= kShrinkAfter) return true;  // to shrink the skin
  // A pair's separation changes by at most |dx_i| + |dx_j| + |dh s| <= ... + |dL| + |d tilts|_1
  // (its image shift s has components in {-1, 0, 1} for any pair that can touch): the list
  // stays complete while 2 max |dx| + |dL| + |d tilts|_1 <= skin.
  const double dl = (L_ - ref_L_).norm() + (tilt_ - ref_tilt_).lpNorm<1>();
  if (!(dl < skin_)) return true;
  const double half = 0.5 * (skin_ - dl);
  const double limit2 = half * half;
  const double *x = q, *y = q + n_, *z = q + 2 * n_;
  const double *rx = ref_.data(), *ry = rx + n_, *rz = rx + 2 * n_;
  for (std::size_t k = 0; k < n_; ++k) {
    const double dx = x[k] - rx[k], dy = y[k] - ry[k], dz = z[k] - rz[k];
    if (dx * dx + dy * dy + dz * dz > limit2) return true;
  }
  return false;
}

Vec3 SoftForceField::Widths(const Vec3& L, const Vec3& tilt) {
  if (tilt.isZero(0.0)) return L;
  return Box::Triclinic(L[0], L[1], L[2], tilt[0], tilt[1], tilt[2]).PerpendicularWidths();
}

double SoftForceField::CheckBox(const Vec3& L, const Vec3& tilt) const {
  if (!L.allFinite() || !(L.minCoeff() > 0.0)) throw Error("force field: box lengths must be finite and > 0");
  if (!tilt.allFinite()) throw Error("force field: box tilts must be finite");
  const double cutoff = 2.0 * max_radius_ + base_skin_;
  const Vec3 w = Widths(L, tilt);
  if (!(cutoff <= 0.5 * w.minCoeff())) {
    std::ostringstream s;
    s << "force field: search radius 2*R_max + skin = " << cutoff << " exceeds half the shortest box "
      << (tilt.isZero(0.0) ? "length " : "width ") << 0.5 * w.minCoeff() << " (box too small"
      << (tilt.isZero(0.0) ? "" : " or too tilted") << ")";
    throw Error(s.str());
  }
  return w.minCoeff();
}

void SoftForceField::SetBoxLengths(const Vec3& L) {
  const double width = CheckBox(L, tilt_);
  L_ = L;
  FitSkin(width);
}

void SoftForceField::FitSkin(double width) {
  const double fit = 0.5 * width - 2.0 * max_radius_;  // the widest the box allows
  if (skin_ > fit) {
    skin_ = std::max(base_skin_, fit);
    stale_ = true;  // the list's search radius no longer fits the box: rebuild before evaluating
  }
}

void SoftForceField::SetBox(const Mat3& h) {
  if (!(h(1, 0) == 0.0 && h(2, 0) == 0.0 && h(2, 1) == 0.0))
    throw Error("force field: the cell matrix must be upper triangular (LAMMPS's triclinic convention)");
  const Vec3 L(h(0, 0), h(1, 1), h(2, 2)), tilt(h(0, 1), h(0, 2), h(1, 2));
  const double width = CheckBox(L, tilt);
  L_ = L;
  tilt_ = tilt;
  FitSkin(width);
}


void SoftForceField::Rebuild(const double* q) {
  for (std::size_t k = 0; k < 3 * n_; ++k)
    if (!std::isfinite(q[k])) throw Error("force field: non-finite position");
  if (builds_ > 0) {  // the skin from the evaluations since the last build
    if (evals_since_build_ < kGrowBelow) skin_ = std::min(2.0 * skin_, kMaxSkinFactor * base_skin_);
    else if (evals_since_build_ >= kShrinkAfter) skin_ = std::max(0.5 * skin_, base_skin_);
    FitSkin(Widths(L_, tilt_).minCoeff());
  }
  evals_since_build_ = 0;
  stale_ = false;
  ref_.assign(q, q + 3 * n_);
  ref_L_ = L_;
  ref_tilt_ = tilt_;
  BuildList(q);
  if (team_) BuildChunks();
  ++builds_;
}

// Chunks of consecutive grains with about equal numbers of listed pairs, room for the terms of
// their contacts, and the pairs that cross from a chunk into a later one, by their second grain
// (in ascending pair order).
void SoftForceField::BuildChunks() {
  const std::size_t T = team_->size(), np = pj_.size();
  cgrain_.assign(T + 1, n_);
  cgrain_[0] = 0;
  for (std::size_t t = 1; t < T; ++t) {
    const std::size_t target = np * t / T;  // first grain whose row starts at or after it
    const std::size_t i = std::lower_bound(start_.begin(), start_.end(), target) - start_.begin();
    cgrain_[t] = std::max(cgrain_[t - 1], std::min(i, n_));
  }
  for (std::size_t t = 1; t < T; ++t) cterms_[t].resize(start_[cgrain_[t + 1]] - start_[cgrain_[t]]);
  xstart_.assign(n_ + 1, 0);
  for (std::size_t t = 0; t < T; ++t)
    for (std::size_t p = start_[cgrain_[t]]; p < start_[cgrain_[t + 1]]; ++p)
      if (pj_[p].j >= cgrain_[t + 1]) ++xstart_[pj_[p].j + 1];
  for (std::size_t i = 0; i < n_; ++i) xstart_[i + 1] += xstart_[i];
  xin_.resize(xstart_[n_]);
  std::vector<std::uint32_t> fill(xstart_.begin(), xstart_.end() - 1);
  for (std::size_t t = 0; t < T; ++t)
    for (std::size_t a = cgrain_[t]; a < cgrain_[t + 1]; ++a)
      for (std::uint32_t p = start_[a]; p < start_[a + 1]; ++p)
        if (pj_[p].j >= cgrain_[t + 1]) xin_[fill[pj_[p].j]++] = CrossPair{static_cast<std::uint32_t>(a), p};
}

void SoftForceField::BuildList(const double* q) {
  const std::size_t n = n_;
  const double *x = q, *y = q + n, *z = q + 2 * n;
  const double cutoff = 2.0 * max_radius_ + skin_;
  const bool tilted = this->tilted();
  const double xy = tilt_[0], xz = tilt_[1], yz = tilt_[2];
  const Vec3 width = Widths(L_, tilt_);  // (cells in fractional coordinates, >= cutoff between faces)
  // Fractional coordinates of a vector in the tilted cell (h upper triangular: back substitution).
  auto fractional = [&](double vx, double vy, double vz, double* f) {
    f[2] = vz / L_[2];
    f[1] = (vy - yz * f[2]) / L_[1];
    f[0] = (vx - xy * f[1] - xz * f[2]) / L_[0];
  };
  int nc[3];
  bool all_pairs = false;
  for (int k = 0; k < 3; ++k) {
    nc[k] = static_cast<int>(std::floor(width[k] / cutoff));
    nc[k] = std::min(nc[k], 1 << 20);
    if (nc[k] < 3) all_pairs = true;
  }
  start_.assign(n + 1, 0);
  pj_.clear();
  const std::size_t reserve = n * 8;
  pj_.reserve(reserve);
  if (!classes_) {
    radsum_.clear();
    c0_.clear();
    c1_.clear();
    c2_.clear();
    radsum_.reserve(reserve);
    c0_.reserve(reserve);
    c1_.reserve(reserve);
    c2_.reserve(reserve);
  }

  // A candidate pair (i, j): its periodic image and whether it lies within the search radius.
  // Images are rounded by the 1.5 * 2^52 addition: round to nearest, as nearbyint, for |v| < 2^51
  // (anything larger, infinite or NaN fails the 127 test all the same), without a library call.
  // Orthorhombic cells with the cell list take raw / L as raw * (1 / L): for a pair within the
  // search radius |raw / L - integer| < 1/3 there (at least 3 cells per direction), so both round
  // alike and the kept pairs and their images are the same bits; the all-pairs path of small
  // boxes, where that bound is 1/2, divides.
  const double inv_l[3] = {1.0 / L_[0], 1.0 / L_[1], 1.0 / L_[2]};
  auto round = [](double v) { return (v + 6755399441055744.0) - 6755399441055744.0; };
  auto test = [&](std::size_t i, std::size_t j, PairImage* pi) __attribute__((always_inline)) {
    const double raw[3] = {x[j] - x[i], y[j] - y[i], z[j] - z[i]};
    double s[3];
    if (!tilted) {
      for (int k = 0; k < 3; ++k) s[k] = -round(all_pairs ? raw[k] / L_[k] : raw[k] * inv_l[k]);
    } else {  // fractional components rounded: the one image closer than half the smallest width, if any
      fractional(raw[0], raw[1], raw[2], s);
      for (double& v : s) v = -round(v);
    }
    if (!(std::fabs(s[0]) <= 127.0 && std::fabs(s[1]) <= 127.0 && std::fabs(s[2]) <= 127.0))
      throw Error("force field: a particle is more than 127 box lengths from the box (positions diverged?)");
    double d[3] = {raw[0] + s[0] * L_[0], raw[1] + s[1] * L_[1], raw[2] + s[2] * L_[2]};  // d = raw + h s
    if (tilted) {
      d[0] += (s[1] * xy + s[2] * xz);  // (this association: the bits of the reference loop)
      d[1] += s[2] * yz;
    }
    const double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    const double rc = radius_[i] + radius_[j] + skin_;
    // (Written last and whole: its byte stores could alias anything the lines above read.)
    *pi = PairImage{static_cast<std::uint32_t>(j),
                    {static_cast<std::int8_t>(s[0]), static_cast<std::int8_t>(s[1]), static_cast<std::int8_t>(s[2])},
                    0};
    return d2 < rc * rc;
  };
  // Appends a kept pair with its class, or its radius sum and law prefactors.
  auto append = [&](std::size_t i, PairImage pi) {
    const std::size_t j = pi.j;
    if (classes_) {
      pi.cls = static_cast<std::uint8_t>(species_[i] * radii_ + species_[j]);
      pj_.push_back(pi);
    } else {
      pj_.push_back(pi);
      AppendPairConstants(radius_[i], radius_[j]);
    }
  };
  auto consider = [&](std::size_t i, std::size_t j) {
    PairImage pi;
    if (test(i, j, &pi)) append(i, pi);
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
    if (tilted) {  // fractional coordinates in [0, 1)
      double f[3];
      fractional(x[i], y[i], z[i], f);
      for (int k = 0; k < 3; ++k) {
        double w = f[k] - std::floor(f[k]);
        if (!(w >= 0.0) || w >= 1.0) w = 0.0;
        ci[k] = std::min(nc[k] - 1, static_cast<int>(w * nc[k]));
      }
    } else {
      const double w[3] = {WrapCoord(x[i], L_[0]), WrapCoord(y[i], L_[1]), WrapCoord(z[i], L_[2])};
      for (int k = 0; k < 3; ++k) ci[k] = std::min(nc[k] - 1, static_cast<int>(w[k] / L_[k] * nc[k]));
    }
    const std::size_t c = (std::size_t(ci[2]) * nc[1] + ci[1]) * nc[0] + ci[0];
    cell_of[i] = static_cast<std::uint32_t>(c);
    ++count[c + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) count[c + 1] += count[c];
  {
    std::vector<std::uint32_t> fill(count.begin(), count.end() - 1);
    for (std::size_t i = 0; i < n; ++i) members[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
  }
  // Each row: every candidate of the 27 cells tested in cell order, branch-free (the outcomes,
  // j > i and within the search radius, are too irregular to predict), the kept ones then sorted
  // by j (each j once: the 27 cells are distinct), so the row is in ascending j.
  std::vector<PairImage> row;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t c = cell_of[i];
    const int cx = static_cast<int>(c % nc[0]), cy = static_cast<int>((c / nc[0]) % nc[1]),
              cz = static_cast<int>(c / (std::size_t(nc[0]) * nc[1]));
    std::size_t nbs[27], candidates = 0;
    int k = 0;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int ax = (cx + dx + nc[0]) % nc[0], ay = (cy + dy + nc[1]) % nc[1], az = (cz + dz + nc[2]) % nc[2];
          nbs[k] = (std::size_t(az) * nc[1] + ay) * nc[0] + ax;
          candidates += count[nbs[k] + 1] - count[nbs[k]];
          ++k;
        }
    if (row.size() < candidates) row.resize(candidates);
    std::size_t kept = 0;
    for (const std::size_t nb : nbs)
      for (std::uint32_t m = count[nb]; m < count[nb + 1]; ++m) {
        const std::uint32_t j = members[m];
        const bool in = test(i, j, &row[kept]);
        kept += static_cast<std::size_t>(in & (j > i));
      }
    // Insertion sort (rows hold a few pairs).
    for (std::size_t a = 1; a < kept; ++a) {
      const PairImage v = row[a];
      std::size_t b = a;
      for (; b > 0 && row[b - 1].j > v.j; --b) row[b] = row[b - 1];
      row[b] = v;
    }
    for (std::size_t a = 0; a < kept; ++a) append(i, row[a]);
    if (pj_.size() >= 0xffffffffULL) throw Error("force field: neighbour list too long");
    start_[i + 1] = static_cast<std::uint32_t>(pj_.size());
  }
}

void SoftForceField::AppendPairConstants(double ri, double rj) {
  const double sum = ri + rj;
  radsum_.push_back(sum);
  if (hertz_) {
    const double rstar = ri * rj / sum;  // EffectiveRadius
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
}

namespace {

// A batch of contacts: inputs (branch vector, squared distance, radius sum, law prefactors,
// grains) and the law's terms. One spare slot for the SSE2 padding.
constexpr int kBatch = 64;
// Lists of at least this many pairs use the branch-free staging loop (Rows; crossover measured
// between N = 3000 (1.1e4 pairs: 6.5 ns per pair with the branch, 7.8 without) and 10^4 (5e4
// pairs: 13.2 against 8.0 ns), bench/force_field.cpp; both loops give the same bits).
constexpr std::size_t kBranchFreePairs = 20000;
struct Batch {  // (3 slots beyond kBatch: Terms pads the contacts to a multiple of 2 or 4)
  alignas(32) double dx[kBatch + 3], dy[kBatch + 3], dz[kBatch + 3], r2[kBatch + 3];
  alignas(32) double rs[kBatch + 3], c0[kBatch + 3], c1[kBatch + 3], c2[kBatch + 3];
  alignas(32) double fr[kBatch + 3], U[kBatch + 3], k[kBatch + 3], F[kBatch + 3], del[kBatch + 3];
  std::uint32_t i[kBatch], j[kBatch];
  // Stages pair p of the list, a grain at (xa, ya, za) to grain j (image s), as slot cnt when
  // the two overlap: branch vector d = x_j - x_a + s L, its square and the pair's constants.
  // True if staged.
  // (The one computation of a pair's geometry: the rows and the chunks' incoming pairs must
  // give the same bits.)
  // kTilt: a triclinic cell, d = x_j - x_a + h s with the tilts xy, xz, yz of h (sh[3..5]).
  template <bool kTilt>
  [[gnu::always_inline]] bool Stage(int cnt, const double* x, const double* y, const double* z, double xa,
                                    double ya, double za, std::uint32_t j, const std::int8_t* s, const double* sh,
                                    std::uint32_t p, const double* radsum, const double* k0, const double* k1,
                                    const double* k2) {  // p: the row of the pair's constants
    double ddx = x[j] - xa + s[0] * sh[0];
    double ddy = y[j] - ya + s[1] * sh[1];
    const double ddz = z[j] - za + s[2] * sh[2];
    if constexpr (kTilt) {
      ddx += s[1] * sh[3] + s[2] * sh[4];
      ddy += s[2] * sh[5];
    }
    const double rr = ddx * ddx + ddy * ddy + ddz * ddz;
    const double sum = radsum[p];
    // The slot is written whatever the outcome (a caller may advance cnt by the result
    // without a branch; a non-contact's slot is overwritten by the next pair).
    dx[cnt] = ddx;
    dy[cnt] = ddy;
    dz[cnt] = ddz;
    r2[cnt] = rr;
    rs[cnt] = sum;
    c0[cnt] = k0[p];
    c1[cnt] = k1[p];
    c2[cnt] = k2[p];
    this->j[cnt] = j;
    return rr < sum * sum;
  }
};

#ifdef JAMPACK_HAVE_WIDE_TERMS
// The Hertz terms four contacts at a time (AVX2; chosen with the minimisers' wide vector loops,
// vec::detail::wide): the same operations per contact as below, so the same bits. The law is
// contact/kernels.h's HertzForce (c43 delta) sd, HertzEnergy ((c815 delta) delta) sd and
// HertzStiffness c2 sd, written out in AVX2 operations in the same order: a 256-bit vector cannot
// pass through the baseline-ISA kernel templates (their ABI), and a test compares the two forms.
__attribute__((target("avx2"))) void HertzTermsWide(Batch& b, int cnt) {
  for (int t = cnt; t & 3; ++t) {  // pad to a multiple of 4 with copies of the last contact (unused)
    b.r2[t] = b.r2[cnt - 1];
    b.rs[t] = b.rs[cnt - 1];
    b.c0[t] = b.c0[cnt - 1];
    b.c1[t] = b.c1[cnt - 1];
    b.c2[t] = b.c2[cnt - 1];
  }
  for (int t = 0; t < cnt; t += 4) {
    const __m256d r = _mm256_sqrt_pd(_mm256_load_pd(b.r2 + t));
    const __m256d delta = _mm256_sub_pd(_mm256_load_pd(b.rs + t), r);
    const __m256d sd = _mm256_sqrt_pd(delta);
    const __m256d F = _mm256_mul_pd(_mm256_mul_pd(_mm256_load_pd(b.c0 + t), delta), sd);
    _mm256_store_pd(b.F + t, F);
    _mm256_store_pd(b.U + t, _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_load_pd(b.c1 + t), delta), delta), sd));
    _mm256_store_pd(b.k + t, _mm256_mul_pd(_mm256_load_pd(b.c2 + t), sd));
    _mm256_store_pd(b.fr + t, _mm256_div_pd(F, r));
    _mm256_store_pd(b.del + t, delta);
  }
}
#endif

// The law's terms of the batch's contacts: F, U, k, F / r and delta. Hertz two contacts at a
// time with SSE2, or four with AVX2 (packed sqrt and division are the same correctly rounded
// operations as the scalar ones, so the bits equal a straight scalar evaluation).
[[gnu::always_inline]] inline void Terms(Batch& b, int cnt, bool hertz, double alpha, double ce) {
#ifdef JAMPACK_HAVE_WIDE_TERMS
  if (hertz && cnt > 0 && vec::detail::wide) {
    HertzTermsWide(b, cnt);
    return;
  }
#endif
  if (hertz) {
    if (cnt & 1) {  // pad to an even count with a copy of the last contact (result unused)
      b.r2[cnt] = b.r2[cnt - 1];
      b.rs[cnt] = b.rs[cnt - 1];
      b.c0[cnt] = b.c0[cnt - 1];
      b.c1[cnt] = b.c1[cnt - 1];
      b.c2[cnt] = b.c2[cnt - 1];
    }
#if defined(__SSE2__)
    for (int t = 0; t < cnt; t += 2) {
      const __m128d r = _mm_sqrt_pd(_mm_load_pd(b.r2 + t));
      const __m128d delta = _mm_sub_pd(_mm_load_pd(b.rs + t), r);
      const __m128d sd = _mm_sqrt_pd(delta);
      const __m128d F = kernel::HertzForce(_mm_load_pd(b.c0 + t), delta, sd);
      _mm_store_pd(b.F + t, F);
      _mm_store_pd(b.U + t, kernel::HertzEnergy(_mm_load_pd(b.c1 + t), delta, sd));
      _mm_store_pd(b.k + t, kernel::HertzStiffness(_mm_load_pd(b.c2 + t), sd));
      _mm_store_pd(b.fr + t, _mm_div_pd(F, r));
      _mm_store_pd(b.del + t, delta);
    }
#else
    for (int t = 0; t < cnt; ++t) {
      const double r = std::sqrt(b.r2[t]);
      const double delta = b.rs[t] - r;
      const double sd = std::sqrt(delta);
      b.F[t] = kernel::HertzForce(b.c0[t], delta, sd);
      b.U[t] = kernel::HertzEnergy(b.c1[t], delta, sd);
      b.k[t] = kernel::HertzStiffness(b.c2[t], sd);
      b.fr[t] = b.F[t] / r;
      b.del[t] = delta;
    }
#endif
  } else {
    for (int t = 0; t < cnt; ++t) {
      const double r = std::sqrt(b.r2[t]);
      const double delta = b.rs[t] - r;
      const double xo = delta * b.c0[t];
      const double xa2 = kernel::HarmonicXa2(xo, alpha);
      b.F[t] = kernel::HarmonicForce(b.c1[t], xa2, xo);
      b.U[t] = kernel::HarmonicEnergy(ce, xa2, xo);
      b.k[t] = kernel::HarmonicStiffness(b.c2[t], xa2);
      b.fr[t] = b.F[t] / r;
      b.del[t] = delta;
    }
  }
}

}  // namespace

// Pairs are evaluated in batches of kBatch contacts, in stages: (1) branch vector and distance
// of each listed pair, the contacts kept; (2) the law's terms (Terms); (3) the sums, in pair
// order. The latency chains of consecutive contacts (sqrt -> sqrt -> division) then overlap.
template <bool kChunked, bool kStore>
void SoftForceField::Rows(const double* q, double* f, double* diag, std::size_t g0, std::size_t g1, Sums* acc,
                          Term* terms) const {
  const std::size_t n = n_, jend = g1;
  const double *x = q, *y = q + n, *z = q + 2 * n;
  double *fx = f, *fy = f + n, *fz = f + 2 * n;
  const double sh[6] = {L_[0], L_[1], L_[2], tilt_[0], tilt_[1], tilt_[2]};
  const PairImage* pj = pj_.data();
  const double *rs = radsum_.data(), *c0 = c0_.data(), *c1 = c1_.data(), *c2 = c2_.data();
  const bool hertz = hertz_, classes = classes_;
  const double alpha = law_.alpha, ce = law_.epsilon / law_.alpha;
  Batch bt;
  int cnt = 0;  // (a register: not in bt, whose int stores could alias it, nor captured)

  // Not inlined, with the sums in locals inside: the pair loop below then keeps its own values
  // (positions of i, box lengths, bases) in registers, and the sums stay in registers here.
  auto flush = [&](const int cnt) __attribute__((noinline)) {
    if (cnt == 0) return;
    Terms(bt, cnt, hertz, alpha, ce);
    double energy = acc->energy, wxx = acc->w[0], wyy = acc->w[1], wzz = acc->w[2], wyz = acc->w[3],
           wxz = acc->w[4], wxy = acc->w[5], sum_fn = acc->fn, sum_ov = acc->ov, kmax = acc->kmax;
    Term* out = kStore ? terms + acc->contacts : nullptr;
    for (int t = 0; t < cnt; ++t) {
      const std::uint32_t i = bt.i[t], j = bt.j[t];
      const double fr = bt.fr[t];
      const double dx = bt.dx[t], dy = bt.dy[t], dz = bt.dz[t];
      const double gx = fr * dx, gy = fr * dy, gz = fr * dz;  // force on j from i
      fx[i] -= gx;
      fy[i] -= gy;
      fz[i] -= gz;
      if (!kChunked || j < jend) {
        fx[j] += gx;
        fy[j] += gy;
        fz[j] += gz;
      }
      if (kStore) {
        Term& o = out[t];
        o.energy = bt.U[t];
        o.w[0] = gx * dx;
        o.w[1] = gy * dy;
        o.w[2] = gz * dz;
        o.w[3] = gy * dz;
        o.w[4] = gx * dz;
        o.w[5] = gx * dy;
        o.fn = bt.F[t];
        o.ov = bt.del[t];
      } else {
        energy += bt.U[t];
        wxx += gx * dx;
        wyy += gy * dy;
        wzz += gz * dz;
        wyz += gy * dz;
        wxz += gx * dz;
        wxy += gx * dy;
        sum_fn += bt.F[t];
        sum_ov += bt.del[t];
      }
      kmax = std::max(kmax, bt.k[t]);
      if (diag) {
        diag[i] += bt.k[t];
        if (!kChunked || j < jend) diag[j] += bt.k[t];
      }
    }
    if (!kStore) {
      acc->energy = energy;
      acc->w[0] = wxx;
      acc->w[1] = wyy;
      acc->w[2] = wzz;
      acc->w[3] = wyz;
      acc->w[4] = wxz;
      acc->w[5] = wxy;
      acc->fn = sum_fn;
      acc->ov = sum_ov;
    }
    acc->kmax = kmax;
    acc->contacts += static_cast<std::size_t>(cnt);
  };

  // Two loops with the same results: a branch on the contact test, which the predictor learns
  // on short lists (the contact pattern barely changes between evaluations), and a branch-free
  // one (every listed pair staged, kept only if in contact) for long lists, where the pattern is
  // too long to learn and every other pair would be a misprediction (bench/force_field.cpp).
  auto rows = [&](auto branch_free, auto tilt) {
    for (std::size_t i = g0; i < g1; ++i) {
      const double xi = x[i], yi = y[i], zi = z[i];
      const std::uint32_t p1 = start_[i + 1];
      for (std::uint32_t p = start_[i]; p < p1; ++p) {
        const PairImage im = pj[p];
        bt.i[cnt] = static_cast<std::uint32_t>(i);
        const std::uint32_t c = classes ? im.cls : p;  // the row of the pair's constants
        const bool contact =
            bt.Stage<decltype(tilt)::value>(cnt, x, y, z, xi, yi, zi, im.j, im.s, sh, c, rs, c0, c1, c2);
        if constexpr (decltype(branch_free)::value) {
          cnt += contact;
        } else {
          if (!contact) continue;
          ++cnt;
        }
        if (cnt == kBatch) {
          flush(cnt);
          cnt = 0;
        }
      }
    }
  };
  const bool long_list = pj_.size() >= kBranchFreePairs;
  if (!tilted()) {
    if (!long_list) rows(std::false_type(), std::false_type());
    else rows(std::true_type(), std::false_type());
  } else {
    if (!long_list) rows(std::false_type(), std::true_type());
    else rows(std::true_type(), std::true_type());
  }
  flush(cnt);
}

void SoftForceField::CrossIn(const double* q, double* f, double* diag, std::size_t g0, std::size_t g1) const {
  const std::size_t n = n_;
  const double *x = q, *y = q + n, *z = q + 2 * n;
  double *fx = f, *fy = f + n, *fz = f + 2 * n;
  const double sh[6] = {L_[0], L_[1], L_[2], tilt_[0], tilt_[1], tilt_[2]};
  const bool tilted = this->tilted();
  const PairImage* pj = pj_.data();
  const double *rs = radsum_.data(), *c0 = c0_.data(), *c1 = c1_.data(), *c2 = c2_.data();
  const double alpha = law_.alpha, ce = law_.epsilon / law_.alpha;
  Batch bt;
  int cnt = 0;
  auto flush = [&]() __attribute__((always_inline)) {
    if (cnt == 0) return;
    Terms(bt, cnt, hertz_, alpha, ce);
    for (int t = 0; t < cnt; ++t) {
      const std::uint32_t j = bt.j[t];
      const double fr = bt.fr[t];
      const double gx = fr * bt.dx[t], gy = fr * bt.dy[t], gz = fr * bt.dz[t];  // as in Rows
      fx[j] += gx;
      fy[j] += gy;
      fz[j] += gz;
      if (diag) diag[j] += bt.k[t];
    }
    cnt = 0;
  };
  for (std::size_t j = g0; j < g1; ++j)
    for (std::uint32_t e = xstart_[j]; e < xstart_[j + 1]; ++e) {
      const std::uint32_t a = xin_[e].a, p = xin_[e].p, c = classes_ ? pj[p].cls : p;
      // The branch vector exactly as Rows computes it for this pair.
      const bool contact =
          tilted ? bt.Stage<true>(cnt, x, y, z, x[a], y[a], z[a], static_cast<std::uint32_t>(j), pj[p].s, sh, c, rs,
                                  c0, c1, c2)
                 : bt.Stage<false>(cnt, x, y, z, x[a], y[a], z[a], static_cast<std::uint32_t>(j), pj[p].s, sh, c, rs,
                                   c0, c1, c2);
      if (!contact) continue;
      if (++cnt == kBatch) flush();
    }
  flush();
}

void SoftForceField::Evaluate(const double* q, double* f, ForceFieldResult* out, double* diag) const {
  const std::size_t n = n_;
  ++evals_since_build_;
  Sums acc;
  if (!team_) {
    std::fill(f, f + 3 * n, 0.0);
    if (diag) std::fill(diag, diag + n, 0.0);
    Rows<false, false>(q, f, diag, 0, n, &acc, nullptr);
  } else {
    // Chunk t: zero its grains, add the forces coming in from earlier chunks (pairs listed
    // before all of the chunk's own), then its rows: chunk 0 with the running sums, the others
    // storing their contacts' terms, which are then added on in chunk order.
    struct {
      const double* q;
      double *f, *diag;
    } a{q, f, diag};
    team_->Run([this, &a](std::size_t t) {  // (two pointers: no allocation in std::function)
      const double* q = a.q;
      double *f = a.f, *diag = a.diag;
      const std::size_t g0 = cgrain_[t], g1 = cgrain_[t + 1];
      for (int k = 0; k < 3; ++k) std::fill(f + k * n_ + g0, f + k * n_ + g1, 0.0);
      if (diag) std::fill(diag + g0, diag + g1, 0.0);
      csums_[t] = Sums();
      if (t == 0) {
        Rows<true, false>(q, f, diag, g0, g1, &csums_[0], nullptr);
      } else {
        CrossIn(q, f, diag, g0, g1);
        Rows<true, true>(q, f, diag, g0, g1, &csums_[t], cterms_[t].data());
      }
    });
    acc = csums_[0];
    double energy = acc.energy, wxx = acc.w[0], wyy = acc.w[1], wzz = acc.w[2], wyz = acc.w[3], wxz = acc.w[4],
           wxy = acc.w[5], sum_fn = acc.fn, sum_ov = acc.ov;
    for (std::size_t t = 1; t < csums_.size(); ++t) {
      const Term* tm = cterms_[t].data();
      for (std::size_t k = 0, c = csums_[t].contacts; k < c; ++k) {
        energy += tm[k].energy;
        wxx += tm[k].w[0];
        wyy += tm[k].w[1];
        wzz += tm[k].w[2];
        wyz += tm[k].w[3];
        wxz += tm[k].w[4];
        wxy += tm[k].w[5];
        sum_fn += tm[k].fn;
        sum_ov += tm[k].ov;
      }
      acc.kmax = std::max(acc.kmax, csums_[t].kmax);
      acc.contacts += csums_[t].contacts;
    }
    acc.energy = energy;
    acc.w[0] = wxx;
    acc.w[1] = wyy;
    acc.w[2] = wzz;
    acc.w[3] = wyz;
    acc.w[4] = wxz;
    acc.w[5] = wxy;
    acc.fn = sum_fn;
    acc.ov = sum_ov;
  }
  out->energy = acc.energy;
  for (int k = 0; k < 6; ++k) out->virial[k] = acc.w[k];
  out->contacts = acc.contacts;
  out->sum_normal_force = acc.fn;
  out->max_stiffness = acc.kmax;
  out->sum_overlap = acc.ov;
}

}  // namespace jampack
