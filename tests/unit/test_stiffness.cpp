// Stiffness matrix and elastic moduli oracles:
//  - block assembler: 3x3 and 6x6 blocks against a dense assembly, left-out nodes, duplicates;
//  - FCC with nearest-neighbour springs at zero pre-stress: C11 = 2k/a, C12 = C44 = k/a, no
//    non-affine correction, to 1e-10 (exact contacts with F = 0; and the harmonic law at an
//    overlap of 1e-12 of a diameter through ComputeEnergy);
//  - FCC compressed with Hertz contacts: the pre-stress convention, C11 = 2(k+F/r)/a - p,
//    C12 = (k+F/r)/a + p, C44 = (k+F/r)/a - p, and K = (4/3a)(k + 2F/r) = -V dp/dV (derived
//    independently from p(a)), to 1e-10;
//  - simple cubic: C11 = k/a, C12 = C44 = 0, singular Hessian (regularised), "not rigid";
//  - random jammed Hertz packing (N = 100): Hessian against central differences of the forces of
//    ComputeEnergy, every entry to 1e-6 of the largest; Xi and C_affine against differences of
//    forces and stress under affine strains;
//  - CHOLMOD solve against a dense Eigen solve (N = 200) to 1e-10; Eigen SimplicialLDLT too;
//  - linear response against brute force: strains of 1e-7 and 1e-6 applied to box and particles,
//    re-minimised (the library's L-BFGS for normal strains; Newton on independently computed
//    forces in the sheared cell for all six), stress change measured: K, G within 1 %;
//  - bounds K <= K_aff, G <= G_aff on several packings; rattlers; refusal of unbalanced states.
#include "jampack/stiffness/moduli.h"

#include "jampack/analysis/contacts.h"
#include "jampack/core/error.h"
#include "jampack/core/rng.h"
#include "jampack/neighbor/verlet_list.h"
#include "jampack/soft/minimizer.h"
#include "jampack/soft/protocols.h"

#include "support/lattice.h"
#include "support/soft_jammed.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <string>

namespace jampack {
namespace {

const double kR = 1e-4;  // [m]

// ---------------------------------------------------------------------------------------------
// Lattices

Packing Fcc(int cells, double a, double R) { return testing_support::Fcc(cells, a, R); }

using testing_support::SimpleCubic;

// Every pair at distance `bond` (to 1e-9) as a contact with force F and stiffness k.
std::vector<PairContact> BondContacts(const Packing& p, double bond, double force, double k) {
  std::vector<PairContact> v;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const Vec3 d = p.box.MinimumImage(p.position[j] - p.position[i]);
      if (std::abs(d.norm() - bond) > 1e-9 * bond) continue;
      PairContact c;
      c.i = i;
      c.j = j;
      c.branch = d;
      c.normal_force = force;
      c.stiffness = k;
      c.overlap = 0.0;
      v.push_back(c);
    }
  return v;
}

double MaxAbs(const Matrix6& m) { return m.cwiseAbs().maxCoeff(); }

// ---------------------------------------------------------------------------------------------
// Random jammed packings (support/soft_jammed.h).

State Jammed(std::size_t n, std::uint64_t seed, double pressure) {
  return testing_support::SoftJammed(n, seed, pressure, kR);
}

const State& JammedCached(std::size_t n, std::uint64_t seed, double pressure) {
  static std::map<std::tuple<std::size_t, std::uint64_t, double>, State> cache;
  const auto key = std::make_tuple(n, seed, pressure);
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, Jammed(n, seed, pressure)).first;
  return it->second;
}

// ---------------------------------------------------------------------------------------------
// Independent evaluation in a deformed (possibly triclinic) cell: the reference packing's pairs
// (with their periodic images fixed), every branch vector mapped by the deformation gradient F
// and moved by displacements u: d = F (x_j + h s - x_i) + u_j - u_i. Forces, virial stress
// (compressive positive) over the deformed volume det(F) V, and the contact list.

struct PairRef {
  std::size_t i, j;
  Vec3 d0;  // reference branch vector
};

std::vector<PairRef> PairsOf(const Packing& p, const std::vector<char>* keep = nullptr) {
  VerletList list(0.2 * kR);
  list.Build(p);
  std::vector<PairRef> v;
  for (const NeighborPair& q : list.pairs()) {
    if (keep && (!(*keep)[q.i] || !(*keep)[q.j])) continue;
    v.push_back({q.i, q.j, p.box.MinimumImage(p.position[q.j] - p.position[q.i])});
  }
  return v;
}

struct Eval {
  std::vector<Vec3> force;
  Mat3 stress = Mat3::Zero();
  std::vector<PairContact> contacts;
  double mean_force = 0.0;
};

Eval Evaluate(const Packing& ref, const std::vector<PairRef>& pairs, const Mat3& F, const std::vector<Vec3>& u,
              const ContactLaw& law) {
  Eval e;
  e.force.assign(ref.size(), Vec3::Zero());
  const double V = F.determinant() * ref.box.Volume();
  NormalResponse nr;
  for (const PairRef& q : pairs) {
    Vec3 d = F * q.d0;
    if (!u.empty()) d += u[q.j] - u[q.i];
    const double r = d.norm();
    const double delta = ref.radius[q.i] + ref.radius[q.j] - r;
    if (!law.Evaluate(ref.radius[q.i], ref.radius[q.j], delta, &nr)) continue;
    const Vec3 f = (nr.force / r) * d;
    e.force[q.j] += f;
    e.force[q.i] -= f;
    e.stress += f * d.transpose();
    PairContact c;
    c.i = q.i;
    c.j = q.j;
    c.branch = d;
    c.overlap = delta;
    c.normal_force = nr.force;
    c.stiffness = nr.stiffness;
    e.contacts.push_back(c);
    e.mean_force += nr.force;
  }
  e.stress /= V;
  if (!e.contacts.empty()) e.mean_force /= static_cast<double>(e.contacts.size());
  return e;
}

// Non-rattler mask of a packing (recursive, < 4 force-bearing contacts).
std::vector<char> NonRattlers(const std::vector<PairContact>& contacts, std::size_t n) {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (const PairContact& c : contacts) pairs.emplace_back(c.i, c.j);
  std::vector<char> r = RecursiveRattlers(n, pairs, 4);
  for (char& c : r) c = !c;
  return r;
}

// ---------------------------------------------------------------------------------------------

TEST(BlockAssembler, MatchesDenseAssemblyForBlockSizes3And6) {
  for (int b : {3, 6}) {
    // Five nodes, node 2 left out; blocks numbered out of order.
    const std::vector<std::int64_t> map = {3, 0, -1, 1, 2};
    BlockAssembler as(b, map);
    EXPECT_EQ(as.blocks(), 4u);
    EXPECT_EQ(as.rows(), 4u * b);
    Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(5 * b, 5 * b);  // all five nodes, node order
    Rng rng(3);
    auto random_sym = [&] {
      Eigen::MatrixXd m(b, b);
      for (int r = 0; r < b; ++r)
        for (int c = 0; c < b; ++c) m(r, c) = rng.Uniform(-1, 1);
      return Eigen::MatrixXd(m + m.transpose());
    };
    const std::pair<int, int> pairs[] = {{0, 1}, {1, 3}, {4, 0}, {2, 3}, {3, 1}, {0, 4}};  // duplicates on purpose
    for (const auto& pr : pairs) {
      const Eigen::MatrixXd kii = random_sym(), kjj = random_sym();
      Eigen::MatrixXd kij(b, b);
      for (int r = 0; r < b; ++r)
        for (int c = 0; c < b; ++c) kij(r, c) = rng.Uniform(-1, 1);
      as.AddPair(pr.first, pr.second, kii, kij, kjj);
      dense.block(pr.first * b, pr.first * b, b, b) += kii;
      dense.block(pr.second * b, pr.second * b, b, b) += kjj;
      dense.block(pr.first * b, pr.second * b, b, b) += kij;
      dense.block(pr.second * b, pr.first * b, b, b) += kij.transpose();
    }
    Mat3 k3;
    k3 << 2, 1, 0, 1, 3, 0.5, 0, 0.5, 4;
    as.AddCentralPair(1, 4, k3);
    dense.block(1 * b, 1 * b, 3, 3) += k3;
    dense.block(4 * b, 4 * b, 3, 3) += k3;
    dense.block(1 * b, 4 * b, 3, 3) -= k3;
    dense.block(4 * b, 1 * b, 3, 3) -= k3;
    const SparseMatrix up = as.BuildUpper();
    const Eigen::MatrixXd got = FullFromUpper(up).toDense();
    // The dense matrix restricted to the kept nodes, in block order.
    Eigen::MatrixXd want(4 * b, 4 * b);
    for (int r = 0; r < 5; ++r)
      for (int c = 0; c < 5; ++c)
        if (map[r] >= 0 && map[c] >= 0) want.block(map[r] * b, map[c] * b, b, b) = dense.block(r * b, c * b, b, b);
    EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-14) << "block size " << b;
    // Upper triangle only, sorted row indices in every column.
    for (Eigen::Index c = 0; c < up.outerSize(); ++c) {
      std::int64_t last = -1;
      for (SparseMatrix::InnerIterator it(up, c); it; ++it) {
        EXPECT_LE(it.row(), c);
        EXPECT_GT(it.row(), last);
        last = it.row();
      }
    }
  }
  EXPECT_THROW(BlockAssembler(3, {0, 0}), Error);
  EXPECT_THROW(BlockAssembler(3, {0, 2}), Error);
}

// FCC, nearest-neighbour springs k, zero pre-stress: C11 = 2k/a, C12 = C44 = k/a exactly, the
// other entries zero, and no non-affine relaxation (every site is a centre of inversion).
TEST(Moduli, FccZeroPrestressExact) {
  const double a = 2.0 * std::sqrt(2.0) * kR, k = 1.234e5;
  const Packing p = Fcc(3, a, kR);
  const std::vector<PairContact> contacts = BondContacts(p, a / std::sqrt(2.0), 0.0, k);
  ASSERT_EQ(contacts.size(), 6u * p.size());
  ModuliOptions o;
  o.law.kind = ContactLaw::kHarmonic;
  o.solver = ModuliOptions::Solver::kCholmod;
  const ModuliSummary s = ComputeModuliFromContacts(o, contacts, p.size(), p.box.Volume());
  std::printf("  %s\n", s.BriefReport().c_str());
  Matrix6 want = Matrix6::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) want(i, j) = (i == j ? 2.0 : 1.0) * k / a;
  for (int i = 3; i < 6; ++i) want(i, i) = k / a;
  EXPECT_LT(MaxAbs(s.c_affine - want), 1e-10 * k / a);
  EXPECT_LT(MaxAbs(s.c_relaxed - want), 1e-10 * k / a);
  EXPECT_LT(MaxAbs(s.c_born - want), 1e-10 * k / a);
  EXPECT_NEAR(s.bulk / (4.0 / 3.0 * k / a), 1.0, 1e-10);  // (C11 + 2 C12)/3
  EXPECT_NEAR(s.shear / (4.0 / 5.0 * k / a), 1.0, 1e-10); // (C11 - C12 + 3 C44)/5
  EXPECT_TRUE(s.positive_definite);
  EXPECT_FALSE(s.regularized);
  EXPECT_TRUE(s.rigid);
  EXPECT_EQ(s.n_rattlers, 0u);
  EXPECT_EQ(s.dofs, 3u * (p.size() - 1));
  EXPECT_EQ(s.residual, 0.0);

  // The same through ComputeEnergy with the harmonic law at an overlap of 1e-12 of a diameter:
  // the pre-stress terms are then ~1e-12 of the Born term.
  const double sigma = 2.0 * kR;
  const double r_nn = sigma * (1.0 - 1e-12);
  const Packing q = Fcc(3, r_nn * std::sqrt(2.0), kR);
  ModuliOptions h;
  h.law.kind = ContactLaw::kHarmonic;
  h.law.epsilon = k * sigma * sigma;  // k = epsilon / sigma^2
  h.require_equilibrium = false;      // forces ~1e-12 k sigma: their imbalance is round-off
  const ModuliSummary t = ComputeModuli(h, q);
  const double aq = r_nn * std::sqrt(2.0);
  Matrix6 wq = want * (a / aq);
  EXPECT_EQ(t.contacts, 6u * q.size());
  EXPECT_LT(MaxAbs(t.c_relaxed - wq), 1e-10 * k / a) << t.c_relaxed;
  EXPECT_TRUE(t.rigid);
}

// FCC compressed affinely, Hertz contacts: every bond has the same F, k, r; no relaxation.
// Pre-stress convention: C11 = 2(k + F/r)/a - p, C12 = (k + F/r)/a + p, C44 = (k + F/r)/a - p,
// with p = 4 sqrt(2) F / a^2. Independently, K = -V dp/dV from p(a) = 4 sqrt(2) F(a)/a^2:
// K = (4 / 3a)(k + 2F/r).
TEST(Moduli, FccHertzPrestressConvention) {
  const double a0 = 2.0 * std::sqrt(2.0) * kR;
  const double a = a0 * (1.0 - 4e-3);  // delta/R = 8e-3
  const Packing p = Fcc(3, a, kR);
  ModuliOptions o;
  const ModuliSummary s = ComputeModuli(o, p);
  std::printf("  %s\n", s.BriefReport().c_str());
  const double r = a / std::sqrt(2.0), delta = 2.0 * kR - r;
  NormalResponse nr;
  ASSERT_TRUE(o.law.Evaluate(kR, kR, delta, &nr));
  const double F = nr.force, k = nr.stiffness;
  const double pr = 4.0 * std::sqrt(2.0) * F / (a * a);
  EXPECT_NEAR(s.pressure / pr, 1.0, 1e-12);
  const double c = (k + F / r) / a;
  Matrix6 want = Matrix6::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) want(i, j) = i == j ? 2.0 * c - pr : c + pr;
  for (int i = 3; i < 6; ++i) want(i, i) = c - pr;
  EXPECT_LT(MaxAbs(s.c_affine - want), 1e-10 * c) << s.c_affine;
  EXPECT_LT(MaxAbs(s.c_relaxed - want), 1e-10 * c) << s.c_relaxed;
  EXPECT_NEAR(s.bulk / (4.0 / (3.0 * a) * (k + 2.0 * F / r)), 1.0, 1e-10);
  EXPECT_TRUE(s.rigid);
  EXPECT_TRUE(s.positive_definite);
  ASSERT_TRUE(s.emt_available);
  // EMT with Z = 12, phi of FCC, the same p: the affine K of an isotropic network with equal
  // contacts. FCC is not isotropic, but K is (the bulk response of a cubic crystal).
  std::printf("  K %.6g  K_emt %.6g  (ratio %.4f)\n", s.bulk, s.bulk_emt, s.bulk / s.bulk_emt);
  EXPECT_NEAR(s.bulk / s.bulk_emt, 1.0, 0.02);
}

// Simple cubic, nearest-neighbour springs: C11 = k/a, C12 = C44 = 0; lines of particles slide
// freely (zero modes beyond translations): regularised solve, not rigid.
TEST(Moduli, SimpleCubicIsNotRigid) {
  const double a = 2.0 * kR, k = 3e4;
  const Packing p = SimpleCubic(4, a, kR);
  const std::vector<PairContact> contacts = BondContacts(p, a, 0.0, k);
  ASSERT_EQ(contacts.size(), 3u * p.size());
  for (ModuliOptions::Solver solver : {ModuliOptions::Solver::kCholmod, ModuliOptions::Solver::kEigenLdlt,
                                       ModuliOptions::Solver::kDense}) {
    ModuliOptions o;
    o.law.kind = ContactLaw::kHarmonic;
    o.solver = solver;
    o.min_contacts = 4;  // 6 contacts each: no rattlers
    const ModuliSummary s = ComputeModuliFromContacts(o, contacts, p.size(), p.box.Volume());
    std::printf("  %s: %s\n", SolverName(solver), s.BriefReport().c_str());
    Matrix6 want = Matrix6::Zero();
    for (int i = 0; i < 3; ++i) want(i, i) = k / a;
    EXPECT_LT(MaxAbs(s.c_relaxed - want), 1e-10 * k / a) << s.c_relaxed;
    EXPECT_LT(std::abs(s.shear_components.yz), 1e-10 * k / a);
    EXPECT_FALSE(s.rigid);
    EXPECT_FALSE(s.positive_definite);
    EXPECT_TRUE(s.regularized);
    EXPECT_GT(s.shift, 0.0);
    EXPECT_NE(s.message.find("regularised"), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("NOT rigid"), std::string::npos) << s.message;
  }
}

// Rattlers: an extra particle touching the FCC crystal through 3 (force-free) contacts is removed
// (it would add zero modes) and changes nothing.
TEST(Moduli, RattlersAreRemovedRecursively) {
  const double a = 2.0 * std::sqrt(2.0) * kR, k = 1e5;
  const Packing p = Fcc(3, a, kR);
  std::vector<PairContact> contacts = BondContacts(p, a / std::sqrt(2.0), 0.0, k);
  const std::size_t n = p.size() + 2;
  // Particle n-2 has 3 contacts (a rattler); n-1 has 4, one of them with n-2, so it becomes a
  // rattler only once n-2 is removed.
  auto add = [&](std::size_t i, std::size_t j, const Vec3& d) {
    PairContact c;
    c.i = std::min(i, j);
    c.j = std::max(i, j);
    c.branch = i < j ? d : Vec3(-d);
    c.stiffness = k;
    contacts.push_back(c);
  };
  add(0, n - 2, Vec3(kR, kR, 0));
  add(1, n - 2, Vec3(0, kR, kR));
  add(n - 2, n - 1, Vec3(2 * kR, 0, 0));
  add(3, n - 1, Vec3(0, 2 * kR, 0));
  add(4, n - 1, Vec3(0, 0, 2 * kR));
  add(5, n - 1, Vec3(2 * kR, 0, 0));
  ModuliOptions o;
  o.law.kind = ContactLaw::kHarmonic;
  const ModuliSummary s = ComputeModuliFromContacts(o, contacts, n, p.box.Volume());
  EXPECT_EQ(s.n_rattlers, 2u);
  EXPECT_EQ(s.contacts_nonrattler, 6u * p.size());
  Matrix6 want = Matrix6::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) want(i, j) = (i == j ? 2.0 : 1.0) * k / a;
  for (int i = 3; i < 6; ++i) want(i, i) = k / a;
  EXPECT_LT(MaxAbs(s.c_relaxed - want), 1e-10 * k / a);
  EXPECT_TRUE(s.positive_definite);
}

// Hessian of a random jammed Hertz packing against central differences of the analytic forces
// (ComputeEnergy), all 3N x 3N entries (no rattler removal, no pinning).
TEST(Stiffness, HessianMatchesFiniteDifferences) {
  const State& st = JammedCached(100, 11, 1e6);
  Packing p = st.packing;
  const ContactLaw law;
  const std::vector<PairContact> contacts = ForceContacts(p, law);
  StiffnessOptions so;
  so.min_contacts = 0;
  so.pin_one_particle = false;
  const StiffnessSystem sys = AssembleStiffness(contacts, p.size(), so);
  ASSERT_EQ(sys.dofs(), 3 * p.size());
  const Eigen::MatrixXd h = FullFromUpper(sys.hessian).toDense();
  double min_overlap = 1e300;
  for (const PairContact& c : contacts) min_overlap = std::min(min_overlap, c.overlap);
  VerletList list(0.2 * kR);
  list.Build(p);
  const double step = 1e-7 * kR;
  const std::size_t n = p.size();
  Eigen::MatrixXd fd(3 * n, 3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      const double x0 = p.position[i][a];
      p.position[i][a] = x0 + step;
      const EnergyResult plus = ComputeEnergy(p, law, list, false);
      p.position[i][a] = x0 - step;
      const EnergyResult minus = ComputeEnergy(p, law, list, false);
      p.position[i][a] = x0;
      for (std::size_t m = 0; m < n; ++m)
        for (int b = 0; b < 3; ++b)
          fd(3 * m + b, 3 * i + a) = -(plus.force[m][b] - minus.force[m][b]) / (2.0 * step);
    }
  const double scale = h.cwiseAbs().maxCoeff();
  const double err = (h - fd).cwiseAbs().maxCoeff();
  std::printf("  max |H| = %.6g N/m, max |H - H_fd| = %.3g N/m (relative %.3g); smallest overlap %.3g R\n", scale,
              err, err / scale, min_overlap / kR);
  EXPECT_LT(err, 1e-6 * scale);
  EXPECT_LT((h - h.transpose()).cwiseAbs().maxCoeff(), 1e-14 * scale);
}

// Xi = d^2U/dx de against differences of the forces under affine strains of +-1e-8 (all six, in
// the sheared cell of the independent evaluator); C_affine against differences of the stress.
TEST(Stiffness, StrainDerivativesMatchFiniteDifferences) {
  const State& st = JammedCached(100, 11, 1e6);
  const Packing& p = st.packing;
  const ContactLaw law;
  const std::vector<PairContact> all = ForceContacts(p, law);
  const std::vector<char> keep = NonRattlers(all, p.size());
  const std::vector<PairRef> pairs = PairsOf(p, &keep);
  const Eval e0 = Evaluate(p, pairs, Mat3::Identity(), {}, law);
  StiffnessOptions so;
  so.pin_one_particle = false;
  const StiffnessSystem sys = AssembleStiffness(e0.contacts, p.size(), so);
  ModuliOptions mo;
  mo.solver = ModuliOptions::Solver::kDense;
  const ModuliSummary s = ComputeModuliFromContacts(mo, e0.contacts, p.size(), p.box.Volume(), p.PackingFraction());
  const double eps = 1e-8;
  Eigen::MatrixXd xi_fd(sys.dofs(), 6);
  Matrix6 c_fd;
  for (int a = 0; a < 6; ++a) {
    Vector6 e = Vector6::Zero();
    e[a] = eps;
    const Eval plus = Evaluate(p, pairs, Mat3::Identity() + StrainTensor(e), {}, law);
    const Eval minus = Evaluate(p, pairs, Mat3::Identity() - StrainTensor(e), {}, law);
    for (std::size_t m = 0; m < p.size(); ++m) {
      const std::int64_t b = sys.node_block[m];
      if (b < 0) continue;
      xi_fd.block<3, 1>(3 * b, a) = -(plus.force[m] - minus.force[m]) / (2.0 * eps);
    }
    c_fd.col(a) = -(StressVoigt(plus.stress) - StressVoigt(minus.stress)) / (2.0 * eps);  // tension positive
  }
  const double xs = sys.xi.cwiseAbs().maxCoeff();
  const double xerr = (sys.xi - xi_fd).cwiseAbs().maxCoeff();
  const double cerr = MaxAbs(s.c_affine - c_fd);
  std::printf("  max |Xi| %.4g N, error %.3g (relative %.3g); max |C_aff| %.4g Pa, error %.3g (relative %.3g)\n", xs,
              xerr, xerr / xs, MaxAbs(s.c_affine), cerr, cerr / MaxAbs(s.c_affine));
  EXPECT_LT(xerr, 1e-6 * xs);
  EXPECT_LT(cerr, 1e-6 * MaxAbs(s.c_affine));
  // Every column of Xi sums to zero over the particles (translation invariance).
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 3; ++b) {
      double sum = 0.0;
      for (std::size_t m = 0; m < sys.dofs() / 3; ++m) sum += sys.xi(3 * m + b, a);
      EXPECT_LT(std::abs(sum), 1e-10 * xs);
    }
}

// CHOLMOD against a dense Eigen solve of the same pinned Hessian (N = 200) with the six Xi columns
// as right-hand sides; Eigen's SimplicialLDLT too; the moduli of all three solvers agree.
TEST(Stiffness, CholmodMatchesDenseSolve) {
  const State& st = JammedCached(200, 21, 1e6);
  const std::vector<PairContact> contacts = ForceContacts(st.packing, ContactLaw{});
  const StiffnessSystem sys = AssembleStiffness(contacts, st.packing.size());
  const Eigen::MatrixXd h = FullFromUpper(sys.hessian).toDense();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(h, Eigen::EigenvaluesOnly);
  const double cond = es.eigenvalues().maxCoeff() / es.eigenvalues().minCoeff();
  SparseCholesky chol;
  ASSERT_TRUE(chol.Factorize(sys.hessian));
  const Eigen::MatrixXd x = chol.Solve(sys.xi);
  const Eigen::MatrixXd xd = h.ldlt().solve(sys.xi);
  const double err = (x - xd).cwiseAbs().maxCoeff() / xd.cwiseAbs().maxCoeff();
  const double res = (h * x - sys.xi).cwiseAbs().maxCoeff() / sys.xi.cwiseAbs().maxCoeff();
  const CholeskyInfo& ci = chol.info();
  std::printf("  dofs %lld, nnz(H) %lld, nnz(L) %.0f, %s, %s; cond(H) %.3g, pivot ratio %.3g\n"
              "  max |X - X_dense| / max |X| = %.3g, residual %.3g\n",
              static_cast<long long>(ci.n), static_cast<long long>(ci.matrix_nonzeros), ci.factor_nonzeros,
              ci.supernodal ? "supernodal" : "simplicial", ci.ordering.c_str(), cond, ci.pivot_ratio, err, res);
  EXPECT_LT(err, 1e-10);
  EXPECT_LT(res, 1e-12);
  EXPECT_TRUE(ci.positive_definite);
  EXPECT_EQ(ci.minor, ci.n);

  ModuliOptions o;
  const ModuliSummary a = ComputeModuliFromContacts(o, contacts, st.packing.size(), st.packing.box.Volume());
  o.solver = ModuliOptions::Solver::kEigenLdlt;
  const ModuliSummary b = ComputeModuliFromContacts(o, contacts, st.packing.size(), st.packing.box.Volume());
  o.solver = ModuliOptions::Solver::kDense;
  const ModuliSummary c = ComputeModuliFromContacts(o, contacts, st.packing.size(), st.packing.box.Volume());
  std::printf("  %s\n", a.BriefReport().c_str());
  EXPECT_LT(MaxAbs(a.c_relaxed - c.c_relaxed), 1e-10 * MaxAbs(c.c_relaxed));
  EXPECT_LT(MaxAbs(b.c_relaxed - c.c_relaxed), 1e-10 * MaxAbs(c.c_relaxed));
  EXPECT_TRUE(a.positive_definite && b.positive_definite && c.positive_definite);
  EXPECT_EQ(a.rigid, a.min_eigenvalue > o.rigidity_tolerance * a.max_eigenvalue);
}

// Brute force, all six strains: deform box and particles by F = I + E, then Newton iterations on
// the forces of the independent evaluator (pinned particle, rattlers and their contacts left
// out, as in the matrix method) to max|F_i|/<F_n> < 1e-13; returns the stress change per unit
// strain (tension positive, Voigt).
Matrix6 BruteForceNewton(const Packing& p, const ContactLaw& law, double amplitude, int* max_iterations) {
  const std::vector<PairContact> all = ForceContacts(p, law);
  const std::vector<char> keep = NonRattlers(all, p.size());
  const std::vector<PairRef> pairs = PairsOf(p, &keep);
  const Eval e0 = Evaluate(p, pairs, Mat3::Identity(), {}, law);
  Matrix6 c;
  *max_iterations = 0;
  for (int a = 0; a < 6; ++a) {
    Vector6 e = Vector6::Zero();
    e[a] = amplitude;
    const Mat3 F = Mat3::Identity() + StrainTensor(e);
    std::vector<Vec3> u(p.size(), Vec3::Zero());
    Eval ev = Evaluate(p, pairs, F, u, law);
    // Converged at max|F_i|/<F_n> < 1e-11 (the evaluator's round-off floor is ~1e-13 here: eps
    // times k r / <F_n> ~ 1e3); Newton gets there in 2-3 iterations.
    int it = 0;
    double residual = 0.0;
    for (; it < 30; ++it) {
      double mx = 0.0;
      for (std::size_t m = 0; m < p.size(); ++m)
        if (keep[m]) mx = std::max(mx, ev.force[m].norm());
      residual = mx / ev.mean_force;
      if (residual < 1e-11) break;
      const StiffnessSystem sys = AssembleStiffness(ev.contacts, p.size());
      Eigen::VectorXd f(sys.dofs());
      for (std::size_t m = 0; m < p.size(); ++m)
        if (sys.node_block[m] >= 0) f.segment<3>(3 * sys.node_block[m]) = ev.force[m];
      const Eigen::VectorXd du = FullFromUpper(sys.hessian).toDense().ldlt().solve(f);
      for (std::size_t m = 0; m < p.size(); ++m)
        if (sys.node_block[m] >= 0) u[m] += du.segment<3>(3 * sys.node_block[m]);
      ev = Evaluate(p, pairs, F, u, law);
    }
    EXPECT_LT(it, 30) << "Newton did not converge for strain component " << a << " (residual " << residual << ")";
    *max_iterations = std::max(*max_iterations, it);
    c.col(a) = -(StressVoigt(ev.stress) - StressVoigt(e0.stress)) / amplitude;
  }
  return c;
}

// Brute force with the library's minimiser (orthorhombic strains only): strain box and positions
// along x, y or z, minimise (L-BFGS, all particles free), measure the virial stress change.
Eigen::Matrix3d BruteForceMinimize(const Packing& p, const ContactLaw& law, double amplitude) {
  VerletList list(0.2 * kR);
  list.Build(p);
  const EnergyResult e0 = ComputeEnergy(p, law, list, false);
  Eigen::Matrix3d c;
  for (int a = 0; a < 3; ++a) {
    Packing q = p;
    Vec3 f(1, 1, 1);
    f[a] += amplitude;
    const Vec3 L = p.box.Lengths();
    q.box = Box::Orthorhombic(L[0] * f[0], L[1] * f[1], L[2] * f[2]);
    for (Vec3& x : q.position) x = x.cwiseProduct(f);
    MinimizerOptions mo = ProtocolMinimizerDefaults();
    mo.force_tolerance = 1e-13;
    const MinimizerSummary ms = Minimize(mo, law, q);
    EXPECT_EQ(ms.termination, Termination::kConverged) << ms.message;
    VerletList l2(0.2 * kR);
    l2.Build(q);
    const EnergyResult e = ComputeEnergy(q, law, l2, false);
    for (int b = 0; b < 3; ++b) c(b, a) = -(e.stress(b, b) - e0.stress(b, b)) / amplitude;
  }
  return c;
}

TEST(Moduli, LinearResponseMatchesBruteForce) {
  const State& st = JammedCached(100, 11, 1e6);
  const Packing& p = st.packing;
  const ContactLaw law;
  ModuliOptions o;
  const ModuliSummary s = ComputeModuli(o, p);
  std::printf("  %s\n", s.BriefReport().c_str());
  std::printf("  removed force %.3g <F>, rattlers %zu\n", s.removed_force, s.n_rattlers);
  EXPECT_LT(s.removed_force, 1e-6);
  for (double amp : {1e-7, 1e-6}) {
    int iters = 0;
    const Matrix6 c = BruteForceNewton(p, law, amp, &iters);
    const double k = IsotropicBulk(c), g = IsotropicShear(c);
    std::printf("  strain %.0e, Newton (%d iterations at most): K %.6g Pa (matrix %.6g, %+.2e), G %.6g Pa "
                "(matrix %.6g, %+.2e), max entry deviation %.2e of max |C|\n",
                amp, iters, k, s.bulk, k / s.bulk - 1.0, g, s.shear, g / s.shear - 1.0,
                MaxAbs(c - s.c_relaxed) / MaxAbs(s.c_relaxed));
    EXPECT_NEAR(k / s.bulk, 1.0, 0.01);
    EXPECT_NEAR(g / s.shear, 1.0, 0.01);
    EXPECT_LT(MaxAbs(c - s.c_relaxed), 0.01 * MaxAbs(s.c_relaxed));
    const ShearComponents gb = ShearModes(c), gm = s.shear_components;
    EXPECT_NEAR(gb.yz / gm.yz, 1.0, 0.01);
    EXPECT_NEAR(gb.xz / gm.xz, 1.0, 0.01);
    EXPECT_NEAR(gb.xy / gm.xy, 1.0, 0.01);
    EXPECT_NEAR(gb.xx_yy / gm.xx_yy, 1.0, 0.01);

    const Eigen::Matrix3d cm = BruteForceMinimize(p, law, amp);
    const double km = cm.sum() / 9.0;
    const Eigen::Matrix3d block = s.c_relaxed.topLeftCorner<3, 3>();
    const double gm_xy = (cm(0, 0) + cm(1, 1) - cm(0, 1) - cm(1, 0)) / 4.0;
    std::printf("  strain %.0e, L-BFGS: K %.6g Pa (%+.2e), pure shear xx-yy %.6g Pa (matrix %.6g, %+.2e), "
                "max deviation %.2e\n",
                amp, km, km / s.bulk - 1.0, gm_xy, gm.xx_yy, gm_xy / gm.xx_yy - 1.0,
                (cm - block).cwiseAbs().maxCoeff() / block.cwiseAbs().maxCoeff());
    EXPECT_NEAR(km / s.bulk, 1.0, 0.01);
    EXPECT_NEAR(gm_xy / gm.xx_yy, 1.0, 0.01);
    EXPECT_LT((cm - block).cwiseAbs().maxCoeff(), 0.01 * block.cwiseAbs().maxCoeff());
  }
  // The affine response (no relaxation) is visibly stiffer in shear: the test would notice a
  // missing non-affine term.
  std::printf("  G/G_aff = %.4f, K/K_aff = %.4f\n", s.shear / s.shear_affine, s.bulk / s.bulk_affine);
  EXPECT_LT(s.shear / s.shear_affine, 0.9);
}

// Relaxed moduli never exceed the affine ones; the non-affine correction is positive
// semi-definite.
TEST(Moduli, RelaxedBelowAffineOnEveryPacking) {
  int checked = 0;
  for (double pressure : {1e4, 1e6, 1e7})
    for (std::uint64_t seed : {31, 32}) {
      const State& st = JammedCached(100, seed, pressure);
      const ModuliSummary s = ComputeModuli(ModuliOptions{}, st.packing);
      std::printf("  p %.0e seed %llu: K/K_aff %.4f  G/G_aff %.4f  G/K %.4f  %s\n", pressure,
                  static_cast<unsigned long long>(seed), s.bulk / s.bulk_affine, s.shear / s.shear_affine,
                  s.g_over_k, s.message.c_str());
      EXPECT_LE(s.bulk, s.bulk_affine * (1.0 + 1e-9));
      EXPECT_LE(s.shear, s.shear_affine * (1.0 + 1e-9));
      const Matrix6 corr = MandelSymmetric(s.c_affine - s.c_relaxed);
      Eigen::SelfAdjointEigenSolver<Matrix6> es(corr);
      EXPECT_GT(es.eigenvalues().minCoeff(), -1e-9 * es.eigenvalues().maxCoeff());
      EXPECT_GT(s.bulk, 0.0);
      ++checked;
    }
  EXPECT_EQ(checked, 6);
}

TEST(Moduli, RefusesUnbalancedStateAndBadOptions) {
  const State& st = JammedCached(100, 11, 1e6);
  Packing p = st.packing;
  p.position[5] += Vec3(1e-3 * kR, 0, 0);
  ModuliOptions o;
  try {
    ComputeModuli(o, p);
    ADD_FAILURE() << "an unbalanced state was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not in force balance"), std::string::npos) << e.what();
  }
  o.require_equilibrium = false;
  const ModuliSummary s = ComputeModuli(o, p);
  EXPECT_GT(s.residual, 1e-6);
  EXPECT_NE(s.message.find("WARNING not in force balance"), std::string::npos) << s.message;

  ModuliOptions bad;
  bad.regularization = 0.0;
  EXPECT_THROW(ComputeModuli(bad, st.packing), Error);
  bad = ModuliOptions{};
  bad.min_contacts = -1;
  EXPECT_THROW(ComputeModuli(bad, st.packing), Error);
  bad = ModuliOptions{};
  bad.law.material.poisson = 0.7;
  EXPECT_THROW(ComputeModuli(bad, st.packing), Error);
  std::vector<PairContact> broken = ForceContacts(st.packing, ContactLaw{});
  broken[0].j = 1000;
  EXPECT_THROW(ComputeModuliFromContacts(ModuliOptions{}, broken, 100, 1.0), Error);
}

}  // namespace
}  // namespace jampack
