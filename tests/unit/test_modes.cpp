// Lowest Hessian eigenvalues (stiffness/modes.h) against oracles:
//  - jammed Hertz packing (N = 100): the k = 20 lowest from the sparse shift-invert route equal
//    Eigen's dense SelfAdjointEigenSolver on the same Hessian to 1e-9 relative (the 3 dense
//    translations zero to 1e-12 of the mean diagonal); no zero mode;
//  - compressed FCC crystal (Hertz, pre-stressed): every eigenvalue beyond the 3 translations
//    positive, and the lowest 30 equal the analytic phonon spectrum of the 3x3x3-cell crystal,
//    D(q) = sum over the 12 neighbours of (1 - cos q.d) K_d on the 108 allowed wave vectors, to
//    1e-9 (degenerate shells of 6 and 12 modes included), and all 321 by the dense route (k too
//    large for a Lanczos basis);
//  - unit-spring network of a hypostatic hard-sphere packing: zero modes = 3N' - 3 - rank(H) (dense
//    rank), >= 3(N' - 1) - N_c = -(isostatic excess) - 1 (Maxwell), non-zero ones equal to dense;
//  - the moduli's factor reused (P H^+ P at sigma = 0): the same eigenvalues as the shifted
//    factorisation (1e-10) and the dense spectrum (1e-9); another matrix's factor refused; a
//    near-zero mode (1e-12 of the mean diagonal) left to the shifted factorisation, bit for bit;
//  - invalid options and a non-orthorhombic box rejected with an Error.
#include "jampack/stiffness/modes.h"

#include "jampack/contact/hertz.h"
#include "jampack/core/error.h"
#include "jampack/stiffness/hessian.h"
#include "jampack/stiffness/moduli.h"

#include "support/expect_error.h"
#include "support/hard_sphere.h"
#include "support/lattice.h"
#include "support/soft_jammed.h"

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace jampack {
namespace {

const double kR = 1e-4;  // [m]

// Ascending eigenvalues of the full dense Hessian (translations included) of a contact list,
// rattlers removed with the same rule, nothing pinned.
Eigen::VectorXd DenseSpectrum(const std::vector<PairContact>& contacts, std::size_t n, int min_contacts = 4) {
  StiffnessOptions so;
  so.min_contacts = min_contacts;
  so.pin_one_particle = false;
  const StiffnessSystem sys = AssembleStiffness(contacts, n, so);
  const Eigen::MatrixXd h = FullFromUpper(sys.hessian).toDense();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(h, Eigen::EigenvaluesOnly);
  EXPECT_EQ(es.info(), Eigen::Success);
  return es.eigenvalues();
}

TEST(Modes, SparseShiftInvertMatchesDenseOnJammedHertz) {
  const State st = testing_support::SoftJammed(100, 11, 1e6, kR);
  const ContactLaw law;
  LowestModesOptions o;  // k = 20
  const LowestModesSummary s = LowestModes(o, st.packing, law);
  std::printf("  %s\n", s.BriefReport().c_str());
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  ASSERT_EQ(s.eigenvalues.size(), 20u);
  const Eigen::VectorXd d = DenseSpectrum(ForceContacts(st.packing, law), st.packing.size());
  ASSERT_EQ(static_cast<std::size_t>(d.size()), s.dofs);
  // The dense spectrum's 3 lowest are the translations: zero against the mean diagonal.
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(d[i]), 1e-12 * s.mean_diagonal) << i;
  EXPECT_GT(d[3], s.zero_threshold);  // a jammed packing: nothing else is zero
  for (int i = 0; i < 20; ++i) EXPECT_NEAR(s.eigenvalues[i] / d[i + 3], 1.0, 1e-9) << i;
  EXPECT_EQ(s.zero_modes, 0u);
  EXPECT_EQ(s.negative_modes, 0u);
  EXPECT_TRUE(s.jammed);
  EXPECT_LT(s.sigma, 0.0);
}

// The moduli's factorisation (moduli.h, one particle pinned) reused by the modes: the operator
// P H^+ P at sigma = 0 gives the same lowest eigenvalues as the shifted factorisation (1e-10
// relative) and as the dense spectrum (1e-9); a factor of another packing's Hessian is refused
// (the matrices differ) and the modes are then the ones factorised anew, bit for bit.
TEST(Modes, ReusedModuliFactorGivesTheSameSpectrum) {
  const State st = testing_support::SoftJammed(100, 11, 1e6, kR);
  const ContactLaw law;
  const std::vector<PairContact> contacts = ForceContacts(st.packing, law);
  const std::size_t n = st.packing.size();
  LowestModesOptions o;
  const LowestModesSummary s0 = LowestModesFromContacts(o, contacts, n);
  ASSERT_EQ(s0.termination, Termination::kConverged) << s0.message;
  EXPECT_FALSE(s0.factor_reused);
  ModuliOptions mo;
  std::unique_ptr<PinnedFactor> factor;
  const ModuliSummary m = ComputeModuliFromContacts(mo, contacts, n, st.packing.box.Volume(), 0.0, &factor);
  ASSERT_TRUE(m.positive_definite) << m.message;
  ASSERT_TRUE(factor);
  EXPECT_EQ(m.c_relaxed, ComputeModuliFromContacts(mo, contacts, n, st.packing.box.Volume()).c_relaxed);
  const LowestModesSummary s1 = LowestModesFromContacts(o, contacts, n, "contact list", factor.get());
  ASSERT_EQ(s1.termination, Termination::kConverged) << s1.message;
  EXPECT_TRUE(s1.factor_reused);
  EXPECT_EQ(s1.sigma, 0.0);
  EXPECT_EQ(s1.factor_seconds, 0.0);
  ASSERT_EQ(s1.eigenvalues.size(), s0.eigenvalues.size());
  const Eigen::VectorXd d = DenseSpectrum(contacts, n);
  for (std::size_t i = 0; i < s0.eigenvalues.size(); ++i) {
    EXPECT_NEAR(s1.eigenvalues[i] / s0.eigenvalues[i], 1.0, 1e-10) << i;
    EXPECT_NEAR(s1.eigenvalues[i] / d[i + 3], 1.0, 1e-9) << i;
  }
  EXPECT_EQ(s1.zero_modes, s0.zero_modes);
  EXPECT_EQ(s1.negative_modes, s0.negative_modes);
  EXPECT_TRUE(s1.jammed);

  const State other = testing_support::SoftJammed(100, 12, 1e6, kR);
  const std::vector<PairContact> oc = ForceContacts(other.packing, law);
  const LowestModesSummary s2 = LowestModesFromContacts(o, oc, n, "contact list", factor.get());
  const LowestModesSummary s3 = LowestModesFromContacts(o, oc, n);
  EXPECT_FALSE(s2.factor_reused);
  EXPECT_EQ(s2.eigenvalues, s3.eigenvalues);
  EXPECT_LT(s2.sigma, 0.0);
}

// A near-zero mode: the network unloaded (no pre-stress: H = sum k n n^T, positive
// semi-definite) and one particle's contacts made 1e-12 as stiff. The moduli's
// factor stays positive definite (pivot ratio ~1e-12, above the singular threshold 1e-13), but
// its eigenvalues ~1e-12 of the mean diagonal are below the zero threshold: the reused factor's
// spectrum is not kept, the modes factorise H - sigma I themselves and give exactly the spectrum
// without reuse (three zero modes: the particle's free translations).
TEST(Modes, ReusedFactorIsLeftForTheShiftWhenAModeIsNearZero) {
  const State st = testing_support::SoftJammed(100, 11, 1e6, kR);
  std::vector<PairContact> contacts = ForceContacts(st.packing, ContactLaw{});
  const std::size_t n = st.packing.size(), soft = contacts.front().i;
  for (PairContact& c : contacts) {
    c.normal_force = 0.0;
    if (c.i == soft || c.j == soft) c.stiffness *= 1e-12;
  }
  ModuliOptions mo;
  mo.require_equilibrium = false;
  std::unique_ptr<PinnedFactor> factor;
  const ModuliSummary m = ComputeModuliFromContacts(mo, contacts, n, st.packing.box.Volume(), 0.0, &factor);
  ASSERT_TRUE(m.positive_definite) << m.message;
  ASSERT_TRUE(factor);
  LowestModesOptions o;
  const LowestModesSummary s0 = LowestModesFromContacts(o, contacts, n);
  const LowestModesSummary s1 = LowestModesFromContacts(o, contacts, n, "contact list", factor.get());
  EXPECT_FALSE(s1.factor_reused);
  EXPECT_LT(s1.sigma, 0.0);
  EXPECT_EQ(s1.eigenvalues, s0.eigenvalues);
  EXPECT_EQ(s1.zero_modes, 3u);
  EXPECT_EQ(s0.zero_modes, 3u);
  EXPECT_FALSE(s1.jammed);
}

// FCC crystal of 3^3 cubic cells compressed affinely (delta / R = 8e-3), Hertz contacts: every
// bond has the same F, k, r, and the spectrum is that of the lattice dynamical matrix
//   D(q) = sum_d (1 - cos q.d) K_d,   K_d = k n n^T - (F/r)(I - n n^T),
// over the wave vectors q = 2 pi m / (3a) allowed by the periodic box, m in {0..5}^3: the cube
// of side 4 pi / a holds two copies of the FCC Brillouin zone (the reciprocal lattice is BCC),
// so every one of the 108 distinct q appears twice and the sorted list is read every other entry.
TEST(Modes, CompressedFccIsJammedWithPhononSpectrum) {
  const double a0 = testing_support::FccTouching(kR);
  const double a = a0 * (1.0 - 4e-3);
  const Packing p = testing_support::Fcc(3, a, kR);
  const ContactLaw law;
  LowestModesOptions o;
  o.k = 30;
  const LowestModesSummary s = LowestModes(o, p, law);
  std::printf("  %s\n", s.BriefReport().c_str());
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_EQ(s.n_rattlers, 0u);
  EXPECT_EQ(s.dofs, 3u * 108u);
  EXPECT_EQ(s.zero_modes, 0u);
  EXPECT_EQ(s.negative_modes, 0u);
  EXPECT_TRUE(s.jammed);
  ASSERT_EQ(s.eigenvalues.size(), 30u);
  for (double l : s.eigenvalues) EXPECT_GT(l, s.zero_threshold);

  const double r = a / std::sqrt(2.0), delta = 2.0 * kR - r;
  NormalResponse nr;
  ASSERT_TRUE(law.Evaluate(kR, kR, delta, &nr));
  std::vector<Vec3> nbr;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = -1; z <= 1; ++z)
        if (std::abs(x) + std::abs(y) + std::abs(z) == 2) nbr.push_back(0.5 * a * Vec3(x, y, z));
  ASSERT_EQ(nbr.size(), 12u);
  std::vector<double> all;
  for (int m1 = 0; m1 < 6; ++m1)
    for (int m2 = 0; m2 < 6; ++m2)
      for (int m3 = 0; m3 < 6; ++m3) {
        const Vec3 q = (2.0 * M_PI / (3.0 * a)) * Vec3(m1, m2, m3);
        Mat3 dq = Mat3::Zero();
        for (const Vec3& d : nbr) dq += (1.0 - std::cos(q.dot(d))) * PairStiffnessBlock(d / r, r, nr.force, nr.stiffness);
        Eigen::SelfAdjointEigenSolver<Mat3> es(dq);
        for (int i = 0; i < 3; ++i) all.push_back(es.eigenvalues()[i]);
      }
  std::sort(all.begin(), all.end());
  std::vector<double> phonon;
  for (std::size_t i = 0; i < all.size(); i += 2) phonon.push_back(all[i]);
  ASSERT_EQ(phonon.size(), 324u);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(phonon[i]), 1e-12 * s.mean_diagonal);  // q = 0
  for (int i = 0; i < 30; ++i) EXPECT_NEAR(s.eigenvalues[i] / phonon[i + 3], 1.0, 1e-9) << i;

  // k beyond what Lanczos can hold (its basis would fill the 321 modes): the dense route, the
  // whole spectrum beyond the translations.
  o.k = 400;
  const LowestModesSummary all_modes = LowestModes(o, p, law);
  ASSERT_EQ(all_modes.termination, Termination::kConverged) << all_modes.message;
  ASSERT_EQ(all_modes.eigenvalues.size(), 321u);
  for (int i = 0; i < 321; ++i) EXPECT_NEAR(all_modes.eigenvalues[i] / phonon[i + 3], 1.0, 1e-9) << i;
  EXPECT_EQ(all_modes.zero_modes, 0u);
  EXPECT_TRUE(all_modes.jammed);
}

// Unit springs on the contacts of a hard-sphere packing, with a gap tolerance tight enough that
// the network is hypostatic (isostatic excess E' = N_c - 3(N' - 1) - 1 <= -3). The null space of
// H = sum n n^T is the space of floppy motions: zero modes beyond translations = 3N' - 3 - rank H,
// and rank H <= N_c gives >= 3(N' - 1) - N_c = -E' - 1 (Maxwell; contacts.h's excess counts the
// pressure's degree of freedom too, hence the -1).
TEST(Modes, HypostaticHardSphereNetworkHasMaxwellZeroModes) {
  const State st = testing_support::LsJammed(100, 5, kR);
  ContactNetworkOptions net;
  ContactNetwork cn;
  bool found = false;
  for (double tol = 1e-9; tol > 1e-17; tol /= 10.0) {
    net.gap_tolerance = tol;
    cn = FindContacts(st.packing, net);
    std::printf("  gap tolerance %.0e: N' = %zu, N_c = %zu, excess %ld\n", tol, cn.n_nonrattlers,
                cn.contacts_nonrattler, cn.isostatic_excess);
    if (cn.isostatic_excess <= -3 && cn.n_nonrattlers >= 20) {
      found = true;
      break;
    }
  }
  ASSERT_TRUE(found) << "no gap tolerance made the network hypostatic";
  const long maxwell = -cn.isostatic_excess - 1;  // 3(N' - 1) - N_c
  LowestModesOptions o;
  o.k = static_cast<int>(maxwell) + 20;
  const LowestModesSummary s = LowestModesUnitSprings(o, st.packing, net);
  std::printf("  %s\n", s.BriefReport().c_str());
  ASSERT_EQ(s.termination, Termination::kConverged) << s.message;
  EXPECT_EQ(s.n_nonrattlers, cn.n_nonrattlers);
  EXPECT_EQ(s.contacts_nonrattler, cn.contacts_nonrattler);
  EXPECT_FALSE(s.zero_modes_lower_bound);
  EXPECT_GE(static_cast<long>(s.zero_modes), maxwell);
  EXPECT_FALSE(s.jammed);
  EXPECT_EQ(s.negative_modes, 0u);

  // Dense oracle on the same unit-spring contacts.
  std::vector<PairContact> contacts;
  for (const auto& [i, j] : cn.pairs) {
    PairContact c;
    c.i = i;
    c.j = j;
    c.branch = st.packing.box.MinimumImage(st.packing.position[j] - st.packing.position[i]);
    c.stiffness = 1.0;
    contacts.push_back(c);
  }
  const Eigen::VectorXd d = DenseSpectrum(contacts, st.packing.size());
  ASSERT_EQ(static_cast<std::size_t>(d.size()), s.dofs);
  long dense_zero = 0;
  for (Eigen::Index i = 0; i < d.size(); ++i)
    if (std::abs(d[i]) <= s.zero_threshold) ++dense_zero;
  dense_zero -= 3;  // translations
  EXPECT_EQ(static_cast<long>(s.zero_modes), dense_zero);
  // Rank of H = number of non-zero eigenvalues <= N_c.
  EXPECT_LE(static_cast<long>(s.dofs) - 3 - dense_zero, static_cast<long>(cn.contacts_nonrattler));
  ASSERT_EQ(s.eigenvalues.size(), static_cast<std::size_t>(o.k));
  for (int i = 0; i < o.k; ++i) {
    const double want = d[i + 3];
    if (std::abs(want) <= s.zero_threshold)
      EXPECT_LT(std::abs(s.eigenvalues[i]), 1e-12 * s.mean_diagonal) << i;
    else
      EXPECT_NEAR(s.eigenvalues[i] / want, 1.0, 1e-9) << i;
  }
}

// The vibrational density of states (ComputeVibrationalSpectrum): the sum rule sum omega^2 =
// tr(M^-1 H), its lowest mode equal to the sparse route's lowest eigenvalue over the mass, D
// normalised, omega scaling as 1 / sqrt(density) exactly, and the dense limit enforced.
TEST(Spectrum, SumRuleLowestModeNormalisationAndMassScaling) {
  const State st = testing_support::SoftJammed(100, 11, 1e6, kR);
  const ContactLaw law;
  const std::vector<PairContact> contacts = ForceContacts(st.packing, law);
  SpectrumOptions o;
  const VibrationalSpectrum v = ComputeVibrationalSpectrum(o, contacts, st.packing.radius);
  std::printf("  %s\n", v.BriefReport().c_str());
  EXPECT_EQ(v.omega.size(), 3 * v.n_nonrattlers - 3);
  EXPECT_LT(v.trace_check, 1e-12);
  EXPECT_EQ(v.negative_modes, 0u);
  double integral = 0.0;
  for (std::size_t k = 0; k < v.dos.size(); ++k) integral += v.dos[k] * (v.bin_edges[k + 1] - v.bin_edges[k]);
  EXPECT_NEAR(integral, 1.0, 1e-12);
  // Equal radii: omega_min^2 m = the lowest eigenvalue of H beyond the translations.
  const LowestModesSummary low = LowestModesFromContacts(LowestModesOptions{}, contacts, st.packing.size());
  const double m = o.density * 4.0 / 3.0 * M_PI * kR * kR * kR;
  ASSERT_FALSE(low.eigenvalues.empty());
  EXPECT_NEAR(v.omega.front() * v.omega.front() * m / low.eigenvalues.front(), 1.0, 1e-8);
  EXPECT_GT(v.omega_star, 0.0);
  EXPECT_LE(v.omega_star, v.omega_max);
  SpectrumOptions heavy = o;
  heavy.density = 4.0 * o.density;
  const VibrationalSpectrum w = ComputeVibrationalSpectrum(heavy, contacts, st.packing.radius);
  ASSERT_EQ(w.omega.size(), v.omega.size());
  for (std::size_t k = 0; k < v.omega.size(); k += 17) EXPECT_NEAR(w.omega[k] / v.omega[k], 0.5, 1e-9) << k;
  SpectrumOptions small = o;
  small.max_dofs = 100;
  testing_support::ExpectThrowWith([&] { ComputeVibrationalSpectrum(small, contacts, st.packing.radius); },
                                   "dense solver's limit");
  small = o;
  small.density = 0.0;
  testing_support::ExpectThrowWith([&] { ComputeVibrationalSpectrum(small, contacts, st.packing.radius); }, "density");
}

TEST(Modes, BadOptionsAndBoxesThrowClearly) {
  using testing_support::ExpectThrowWith;
  const Packing p = testing_support::Fcc(2, testing_support::FccTouching(kR) * 0.999, kR);
  const ContactLaw law;
  auto with = [&](auto set, const char* needle) {
    LowestModesOptions o;
    set(o);
    std::string why;
    EXPECT_FALSE(o.IsValid(&why));
    ExpectThrowWith([&] { LowestModes(o, p, law); }, needle);
    ExpectThrowWith([&] { LowestModesUnitSprings(o, p); }, needle);
  };
  with([](LowestModesOptions& o) { o.k = 0; }, "number of eigenvalues k must be >= 1");
  with([](LowestModesOptions& o) { o.zero_tolerance = 0.0; }, "zero-mode tolerance");
  with([](LowestModesOptions& o) { o.zero_tolerance = 1.0; }, "zero-mode tolerance");
  with([](LowestModesOptions& o) { o.zero_tolerance = std::nan(""); }, "zero-mode tolerance");
  with([](LowestModesOptions& o) { o.min_contacts = -1; }, "rattler threshold");
  with([](LowestModesOptions& o) { o.tolerance = 0.0; }, "eigenvalue tolerance");
  with([](LowestModesOptions& o) { o.max_restarts = 0; }, "max restarts");
  with([](LowestModesOptions& o) { o.krylov_dimension = 20; }, "Krylov dimension");
  EXPECT_TRUE(LowestModesOptions{}.IsValid(nullptr));

  ContactNetworkOptions bad_net;
  bad_net.gap_tolerance = -1.0;
  ExpectThrowWith([&] { LowestModesUnitSprings({}, p, bad_net); }, "modes:");

  Packing tri = p;
  Mat3 h = Mat3::Identity() * tri.box.Lengths()[0];
  h(0, 1) = 20.0 * h(0, 0);  // the x faces closer than twice the search radius
  tri.box = Box::FromMatrix(h);
  ExpectThrowWith([&] { LowestModes({}, tri, law); }, "box too small or too tilted");
  ExpectThrowWith([&] { LowestModesFromContacts({}, {}, 0); }, "no particles");
}

}  // namespace
}  // namespace jampack
