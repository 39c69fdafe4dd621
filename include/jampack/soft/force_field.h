#pragma once
// The lean frictionless force loop of the quasi-static stage: energy, forces, virial and the
// convergence figures (contacts, sum of normal forces, largest contact stiffness, the per-grain
// summed stiffness for a diagonal preconditioner) in ONE pass over a half Verlet list.
//
// Layout (what makes it fast; all internal, the interface is the caller's order):
//  - grains are stored in a spatial order (Morton order of their cells at construction), so
//    neighbours are near in memory; order()[k] is the caller's index of internal grain k;
//  - positions and forces are structure-of-arrays: q[k], q[n + k], q[2n + k] are x, y, z of
//    internal grain k (the flat vector the minimisers work on);
//  - the list is compressed-row by grain (j > i only), each pair with its periodic image stored
//    as three small integers (d = q_j - q_i + shift * L), its radius sum and its law prefactor,
//    so an evaluation does no minimum-image rounding, no sqrt of R* and no allocation;
//  - the law's expressions are the shared kernels of contact/kernels.h.
//
// Conventions as in energy.h: d = x_j(image) - x_i, overlap delta = R_i + R_j - |d|, forces
// = -grad U, virial W_ab = sum_contacts f_a d_b with f = F_n n the force on j (stress = W / V,
// compressive positive). Units: whatever the caller's packing is in (SI, or a stage's reduced
// units), consistently.
//
// Periodic cells: orthorhombic, or triclinic with h upper triangular (LAMMPS's convention; the
// images of the list then add the tilts, d = q_j - q_i + h s). The list stays complete while no grain has moved more than
// skin/2 since the last build (NeedsRebuild); positions are never wrapped, so a minimiser's
// vectors stay continuous across rebuilds. The skin adapts at each rebuild: it doubles (up to
// kMaxSkinFactor times the constructor's) when the list lasted fewer than kGrowBelow
// evaluations, and halves (down to the constructor's) when it lasted kShrinkAfter, a rebuild
// being forced then while the skin is above the constructor's. Every result is the same bits
// for any skin (a grain's pairs are evaluated in ascending order whatever the list holds beyond
// its contacts); only the time changes.
//
// Threads (optional): every result is bit-identical for any thread count, and to the serial
// loop. The rows are split into T chunks of consecutive grains (about equal numbers of listed
// pairs). Chunk t first adds, to its own grains, the pairs coming in from earlier chunks
// (re-evaluated: the same operations, the same bits; they come first in each grain's ascending
// pair order), then runs its rows without writing to later chunks' grains, so every grain adds
// its pairs' forces in ascending pair order, as the serial loop does. The running sums (energy,
// virial, sum of F_n and of overlaps) are chunk 0's own, continued over the terms that the
// later chunks store per contact, in chunk order: one running sum in pair order, as serially.
// (The maxima and the contact count do not depend on the order.)
#include "jampack/core/packing.h"
#include "jampack/core/types.h"
#include "jampack/soft/energy.h"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace jampack {

class Team;

struct ForceFieldResult {
  double energy = 0.0;          // U
  double virial[6] = {0, 0, 0, 0, 0, 0};  // W_xx, W_yy, W_zz, W_yz, W_xz, W_xy (symmetric)
  std::size_t contacts = 0;     // pairs with delta > 0
  double sum_normal_force = 0.0;
  double max_stiffness = 0.0;   // max over contacts of k = dF/d(delta)
  double sum_overlap = 0.0;     // sum over contacts of delta
  Mat3 Virial() const;          // W as a matrix
};

class SoftForceField {
 public:
  // Copies radii and box from `packing` and builds the spatial order and the list from its
  // positions. skin > 0 in the packing's length unit. Throws Error for an invalid law or packing,
  // a cell matrix that is not upper triangular, or a box shorter than twice the search radius 2 R_max + skin.
  // threads: of the evaluation, in [1, 256] (results do not depend on it; > 1 starts a team of
  // threads that lives as long as the field).
  SoftForceField(const Packing& packing, const ContactLaw& law, double skin, int threads = 1);
  ~SoftForceField();
  SoftForceField(SoftForceField&&) noexcept;
  SoftForceField& operator=(SoftForceField&&) noexcept;

  std::size_t size() const { return n_; }
  const std::vector<std::size_t>& order() const { return order_; }
  // Caller's positions -> internal SoA vector (3n), and back.
  void Gather(const std::vector<Vec3>& position, double* q) const;
  void Scatter(const double* q, std::vector<Vec3>* position) const;
  // Internal radii (in internal order).
  const std::vector<double>& radius() const { return radius_; }
  const Vec3& box_lengths() const { return L_; }
  bool tilted() const { return tilt_[0] != 0.0 || tilt_[1] != 0.0 || tilt_[2] != 0.0; }
  // Changes the box lengths (isotropic or not; the caller scales the positions it passes to
  // match). The list stays valid: NeedsRebuild accounts for the change of the box since the
  // last build. Throws Error for lengths that are not finite and > 0, or shorter than twice the
  // search radius.
  void SetBoxLengths(const Vec3& L);
  // Changes the whole cell (upper triangular h; lengths and tilts), as SetBoxLengths. Throws
  // Error for a lower entry that is not zero, or a cell narrower than twice the search radius.
  void SetBox(const Mat3& h);

  // True if some grain moved more than (skin - |change of the box lengths| - |change of the
  // tilts|_1)/2 since the last build.
  bool NeedsRebuild(const double* q) const;
  // Rebuild the list at q.
  void Rebuild(const double* q);
  // Rebuild if needed; true if it did.
  bool Update(const double* q) {
    if (!NeedsRebuild(q)) return false;
    Rebuild(q);
    return true;
  }
  std::int64_t builds() const { return builds_; }
  double skin() const { return skin_; }  // the current (adaptive) skin
  // Whether fields constructed from now on may use pair classes (below; default true); returns
  // the previous setting. For tests that compare the two storages (the same bits).
  static bool AllowPairClasses(bool on);
  std::size_t list_size() const { return pj_.size(); }
  int threads() const { return threads_; }

  // Energy and figures at q; forces into f (3n, SoA, overwritten). If diag is given (n), it
  // receives each grain's summed contact stiffness sum_c k_c. The list must be current
  // (Update first): the pairs beyond it are not seen. With threads > 1 the evaluation uses the
  // field's team and scratch: do not call it on one field from two threads at once.
  void Evaluate(const double* q, double* f, ForceFieldResult* out, double* diag = nullptr) const;

 private:
  struct PairImage {
    std::uint32_t j;
    std::int8_t s[3];  // periodic image of j: d = q_j - q_i + s * L
    std::uint8_t cls;  // with classes_: the pair's class (its row of radsum_, c0_, c1_, c2_)
  };
  struct CrossPair {  // a pair (a, j) whose second grain j is in a later chunk than a
    std::uint32_t a, p;  // first grain, index into pj_
  };
  struct Sums {  // running sums (energy, virial W_xx..W_xy, sum F_n, sum delta), maxima, count
    double energy = 0.0, w[6] = {0, 0, 0, 0, 0, 0}, fn = 0.0, ov = 0.0, kmax = 0.0;
    std::size_t contacts = 0;
  };
  struct Term {  // one contact's terms of the running sums (chunks after the first)
    double energy, w[6], fn, ov;
  };
  // Error unless finite, > 0, and the perpendicular widths >= twice the search radius.
  // Returns the shortest perpendicular width.
  double CheckBox(const Vec3& L, const Vec3& tilt) const;
  static Vec3 Widths(const Vec3& L, const Vec3& tilt);  // perpendicular widths
  void BuildList(const double* q);
  // Appends the radius sum and law prefactors of grains of radii ri and rj to radsum_, c0_..c2_.
  void AppendPairConstants(double ri, double rj);
  void BuildChunks();
  // Rows [g0, g1): forces, diag, and the sums into *acc (kStore: the running sums' terms into
  // terms, in pair order, and only the maxima and the count into *acc); with kChunked no
  // writes to grains >= g1.
  template <bool kChunked, bool kStore>
  void Rows(const double* q, double* f, double* diag, std::size_t g0, std::size_t g1, Sums* acc,
            Term* terms) const;
  // Forces (and diag) of the incoming crossing pairs on grains [g0, g1), in ascending pair order.
  void CrossIn(const double* q, double* f, double* diag, std::size_t g0, std::size_t g1) const;

  std::size_t n_ = 0;
  ContactLaw law_;
  bool hertz_ = true;
  double e_star_ = 0.0;
  double skin_ = 0.0, max_radius_ = 0.0;
  // The adaptive skin (above): the constructor's skin, the evaluations since the last build, and
  // whether the box changed so that the list's search radius no longer fits it.
  // (A build costs about 4 evaluations at N = 10^4, and a doubled skin about 7 % more per
  // evaluation: below 30 evaluations a build costs more than the wider shell; the band up to
  // 240 keeps a doubled skin from halving again at once.)
  static constexpr std::int64_t kGrowBelow = 30, kShrinkAfter = 240;
  static constexpr double kMaxSkinFactor = 8.0;
  double base_skin_ = 0.0;
  mutable std::int64_t evals_since_build_ = 0;
  bool stale_ = false;
  // The skin narrowed to what a box of this shortest width allows (not below the constructor's),
  // stale_ if it was.
  void FitSkin(double width);
  Vec3 L_ = Vec3::Ones();
  Vec3 tilt_ = Vec3::Zero();         // xy, xz, yz
  std::vector<std::size_t> order_;
  std::vector<double> radius_;
  std::vector<double> ref_;          // positions at the last build (SoA)
  Vec3 ref_L_ = Vec3::Zero();        // box lengths at the last build
  Vec3 ref_tilt_ = Vec3::Zero();     // and tilts
  std::vector<std::uint32_t> start_;  // CSR offsets, n + 1
  std::vector<PairImage> pj_;
  // Each listed pair's radius sum R_i + R_j and law prefactors (Hertz c43, c815, c2; harmonic
  // inv_sigma, cf, ck): indexed by the pair's position in the list, or, with classes_ (at most
  // kMaxRadii distinct radii, as in mono- and bidisperse packings), by its class
  // species_[i] * radii_ + species_[j], the same values from the same radii in a table that
  // stays in the cache (the list's pairs are then 8 bytes instead of 40).
  static constexpr std::size_t kMaxRadii = 15;
  bool classes_ = false;
  std::size_t radii_ = 0;              // distinct radii (with classes_)
  std::vector<std::uint8_t> species_;  // (with classes_) each grain's index among them
  std::vector<double> radsum_;
  std::vector<double> c0_, c1_, c2_;
  std::int64_t builds_ = 0;
  // Threads (empty with one): the team, chunk t = grains [cgrain_[t], cgrain_[t+1]); the
  // crossing pairs by second grain j (CSR, ascending pair order); scratch: per chunk its sums
  // and (t > 0) its contacts' terms (room for all its listed pairs).
  int threads_ = 1;
  std::unique_ptr<Team> team_;
  std::vector<std::size_t> cgrain_;
  std::vector<std::uint32_t> xstart_;
  std::vector<CrossPair> xin_;
  mutable std::vector<Sums> csums_;
  mutable std::vector<std::vector<Term>> cterms_;
};

}  // namespace jampack
