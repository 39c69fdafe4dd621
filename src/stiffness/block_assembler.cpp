#include "jampack/stiffness/block_assembler.h"

#include "jampack/core/error.h"

#include <algorithm>
#include <numeric>
#include <sstream>

namespace jampack {

BlockAssembler::BlockAssembler(int block_size, std::vector<std::int64_t> node_block)
    : b_(block_size), node_block_(std::move(node_block)) {
  if (b_ < 1) throw Error("block assembler: block size must be >= 1");
  std::int64_t max_block = -1;
  std::size_t kept = 0;
  for (std::int64_t k : node_block_) {
    if (k < -1) throw Error("block assembler: block index must be >= -1");
    if (k >= 0) {
      ++kept;
      max_block = std::max(max_block, k);
    }
  }
  if (max_block + 1 != static_cast<std::int64_t>(kept))
    throw Error("block assembler: the kept nodes' block indices must be 0 .. kept-1");
  std::vector<char> seen(kept, 0);
  for (std::int64_t k : node_block_)
    if (k >= 0) {
      if (seen[static_cast<std::size_t>(k)]) throw Error("block assembler: two nodes share a block index");
      seen[static_cast<std::size_t>(k)] = 1;
    }
  n_blocks_ = kept;
  diag_.assign(n_blocks_ * static_cast<std::size_t>(b_ * b_), 0.0);
}

void BlockAssembler::AddDiagonal(std::size_t i, const Eigen::Ref<const Eigen::MatrixXd>& k) {
  if (k.rows() != b_ || k.cols() != b_) throw Error("block assembler: diagonal block of the wrong size");
  const std::int64_t bi = node_block_.at(i);
  if (bi < 0) return;
  double* d = diag_.data() + static_cast<std::size_t>(bi) * b_ * b_;
  for (int c = 0; c < b_; ++c)
    for (int r = 0; r < b_; ++r) d[c * b_ + r] += k(r, c);
}

void BlockAssembler::AddPair(std::size_t i, std::size_t j, const Eigen::Ref<const Eigen::MatrixXd>& kii,
                             const Eigen::Ref<const Eigen::MatrixXd>& kij,
                             const Eigen::Ref<const Eigen::MatrixXd>& kjj) {
  if (i == j) throw Error("block assembler: a pair needs two different nodes");
  if (kij.rows() != b_ || kij.cols() != b_) throw Error("block assembler: pair block of the wrong size");
  AddDiagonal(i, kii);
  AddDiagonal(j, kjj);
  const std::int64_t bi = node_block_.at(i), bj = node_block_.at(j);
  if (bi < 0 || bj < 0) return;
  // Store as (row < col): block (bi, bj) = kij, or block (bj, bi) = kij^T.
  const bool swap = bi > bj;
  off_row_.push_back(swap ? bj : bi);
  off_col_.push_back(swap ? bi : bj);
  for (int c = 0; c < b_; ++c)
    for (int r = 0; r < b_; ++r) off_val_.push_back(swap ? kij(c, r) : kij(r, c));
}

void BlockAssembler::AddCentralPair(std::size_t i, std::size_t j, const Mat3& k) {
  if (b_ < 3) throw Error("block assembler: a central pair needs blocks of at least 3 rows");
  Eigen::MatrixXd kb = Eigen::MatrixXd::Zero(b_, b_);
  kb.topLeftCorner<3, 3>() = k;
  AddPair(i, j, kb, -kb, kb);
}

SparseMatrix BlockAssembler::BuildUpper() const {
  const std::size_t bb = static_cast<std::size_t>(b_) * b_;
  const std::size_t n_off = off_row_.size();
  // Order the off-diagonal blocks by (col, row); merge duplicates.
  std::vector<std::size_t> order(n_off);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t c) {
    return off_col_[a] != off_col_[c] ? off_col_[a] < off_col_[c] : off_row_[a] < off_row_[c];
  });
  std::vector<std::int64_t> urow, ucol;
  std::vector<double> uval;
  urow.reserve(n_off);
  ucol.reserve(n_off);
  uval.reserve(n_off * bb);
  for (std::size_t k = 0; k < n_off; ++k) {
    const std::size_t e = order[k];
    const double* v = off_val_.data() + e * bb;
    if (!urow.empty() && urow.back() == off_row_[e] && ucol.back() == off_col_[e]) {
      double* u = uval.data() + (urow.size() - 1) * bb;
      for (std::size_t q = 0; q < bb; ++q) u[q] += v[q];
    } else {
      urow.push_back(off_row_[e]);
      ucol.push_back(off_col_[e]);
      uval.insert(uval.end(), v, v + bb);
    }
  }
  // Block column c holds its off-diagonal blocks (rows < c, sorted) then the diagonal block.
  const std::size_t nb = n_blocks_;
  std::vector<std::size_t> first(nb + 1, 0);  // first off-diagonal block of each block column
  for (std::int64_t c : ucol) ++first[static_cast<std::size_t>(c) + 1];
  for (std::size_t c = 0; c < nb; ++c) first[c + 1] += first[c];

  const std::int64_t n = static_cast<std::int64_t>(rows());
  SparseMatrix a(n, n);
  // Scalar column c*b + q: b entries per off-diagonal block, q + 1 from the diagonal block.
  std::size_t nnz = urow.size() * bb + nb * static_cast<std::size_t>(b_ * (b_ + 1) / 2);
  a.resizeNonZeros(static_cast<Eigen::Index>(nnz));
  std::int64_t* outer = a.outerIndexPtr();
  std::int64_t* inner = a.innerIndexPtr();
  double* val = a.valuePtr();
  std::size_t pos = 0;
  for (std::size_t c = 0; c < nb; ++c) {
    for (int q = 0; q < b_; ++q) {
      outer[c * b_ + q] = static_cast<std::int64_t>(pos);
      for (std::size_t k = first[c]; k < first[c + 1]; ++k) {
        const double* v = uval.data() + k * bb;
        for (int p = 0; p < b_; ++p) {
          inner[pos] = urow[k] * b_ + p;
          val[pos++] = v[q * b_ + p];
        }
      }
      const double* d = diag_.data() + c * bb;
      for (int p = 0; p <= q; ++p) {
        inner[pos] = static_cast<std::int64_t>(c) * b_ + p;
        val[pos++] = d[q * b_ + p];
      }
    }
  }
  outer[n] = static_cast<std::int64_t>(pos);
  return a;
}

SparseMatrix FullFromUpper(const SparseMatrix& upper) {
  SparseMatrix full = upper.selfadjointView<Eigen::Upper>();
  full.makeCompressed();
  return full;
}

}  // namespace jampack
