#include "jampack/stiffness/hessian.h"

#include "jampack/analysis/contacts.h"
#include "jampack/contact/hertz.h"
#include "jampack/core/error.h"

#include <cmath>
#include <sstream>
#include <utility>

namespace jampack {

void VoigtPair(int a, int* i, int* j) {
  static const int kI[6] = {0, 1, 2, 1, 0, 0};
  static const int kJ[6] = {0, 1, 2, 2, 2, 1};
  if (a < 0 || a > 5) throw Error("Voigt index must be 0..5");
  *i = kI[a];
  *j = kJ[a];
}

Mat3 VoigtUnitStrain(int a) {
  int i, j;
  VoigtPair(a, &i, &j);
  Mat3 e = Mat3::Zero();
  if (i == j) {
    e(i, i) = 1.0;
  } else {
    e(i, j) = 0.5;
    e(j, i) = 0.5;
  }
  return e;
}

Mat3 StrainTensor(const Vector6& e) {
  Mat3 t = Mat3::Zero();
  for (int a = 0; a < 6; ++a) t += e[a] * VoigtUnitStrain(a);
  return t;
}

Vector6 StressVoigt(const Mat3& s) {
  Vector6 v;
  for (int a = 0; a < 6; ++a) {
    int i, j;
    VoigtPair(a, &i, &j);
    v[a] = s(i, j);
  }
  return v;
}

bool StiffnessOptions::IsValid(std::string* why) const {
  if (min_contacts < 0) {
    if (why) *why = "stiffness: rattler threshold (minimum contacts) must be >= 0";
    return false;
  }
  return true;
}

StiffnessNetwork SelectStiffnessNetwork(std::size_t n, const std::vector<std::pair<std::size_t, std::size_t>>& pairs,
                                        int min_contacts, bool pin_one_particle) {
  StiffnessNetwork net;
  net.rattler = RecursiveRattlers(n, pairs, min_contacts);
  std::vector<int> degree(n, 0);
  for (std::size_t c = 0; c < pairs.size(); ++c) {
    const auto [i, j] = pairs[c];
    if (net.rattler[i] || net.rattler[j]) continue;
    net.kept.push_back(c);
    ++degree[i];
    ++degree[j];
  }
  for (char r : net.rattler) net.n_rattlers += r ? 1 : 0;
  if (pin_one_particle) {
    int best = -1;
    for (std::size_t i = 0; i < n; ++i)
      if (!net.rattler[i] && degree[i] > best) {
        best = degree[i];
        net.pinned = i;
      }
  }
  return net;
}

StiffnessSystem AssembleStiffness(const std::vector<PairContact>& contacts, std::size_t n,
                                  const StiffnessOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(why);
  StiffnessSystem sys;
  sys.n = n;
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  pairs.reserve(contacts.size());
  for (std::size_t c = 0; c < contacts.size(); ++c) {
    const PairContact& pc = contacts[c];
    if (pc.i >= n || pc.j >= n || pc.i == pc.j) {
      std::ostringstream s;
      s << "stiffness: contact " << c << " (" << pc.i << ", " << pc.j << ") is not a pair of particles < " << n;
      throw Error(s.str());
    }
    const double r = pc.branch.norm();
    if (!(r > 0.0) || !std::isfinite(r) || !std::isfinite(pc.normal_force) || !std::isfinite(pc.stiffness)) {
      std::ostringstream s;
      s << "stiffness: contact " << c << " (" << pc.i << ", " << pc.j
        << ") has a zero or non-finite branch vector, force or stiffness";
      throw Error(s.str());
    }
    pairs.emplace_back(pc.i, pc.j);
  }
  StiffnessNetwork net = SelectStiffnessNetwork(n, pairs, options.min_contacts, options.pin_one_particle);
  sys.rattler = std::move(net.rattler);
  sys.n_rattlers = net.n_rattlers;
  sys.kept = std::move(net.kept);
  sys.pinned = net.pinned;
  sys.node_block.assign(n, -1);
  std::int64_t next = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (!sys.rattler[i] && i != sys.pinned) sys.node_block[i] = next++;

  BlockAssembler assembler(3, sys.node_block);
  sys.xi = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(assembler.rows()), 6);
  Mat3 unit[6];
  for (int a = 0; a < 6; ++a) unit[a] = VoigtUnitStrain(a);
  for (std::size_t c : sys.kept) {
    const PairContact& pc = contacts[c];
    const double r = pc.branch.norm();
    const Vec3 nrm = pc.branch / r;
    const Mat3 k = PairStiffnessBlock(nrm, r, pc.normal_force, pc.stiffness);
    assembler.AddCentralPair(pc.i, pc.j, k);
    Eigen::Matrix<double, 3, 6> col;
    for (int a = 0; a < 6; ++a) col.col(a) = k * (unit[a] * pc.branch);
    const std::int64_t bi = sys.node_block[pc.i], bj = sys.node_block[pc.j];
    if (bj >= 0) sys.xi.middleRows<3>(3 * bj) += col;
    if (bi >= 0) sys.xi.middleRows<3>(3 * bi) -= col;
  }
  sys.hessian = assembler.BuildUpper();
  return sys;
}

}  // namespace jampack
