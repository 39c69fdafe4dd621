#pragma once
// Block-sparse assembly of a symmetric stiffness matrix over particles ("nodes").
//
// Every node owns one block of b consecutive rows/columns: b = 3 for a frictionless packing
// (translations), b = 6 when rotations are degrees of freedom (a frictional packing: translations
// then rotations, the later 6N x 6N matrix). The assembler knows nothing about contact laws: a
// pair interaction hands it its b x b blocks, so the frictional matrix (tangential stiffness k_t,
// rotational couplings) is a new caller, not a rewrite.
//
// Nodes can be left out (rattlers, a pinned particle): give them block index -1 in the map; any
// block that touches a left-out node is dropped, which is the same as deleting its rows and
// columns from the full matrix.
//
// Storage: one dense b x b block per node on the diagonal and one per stored pair (i, j) off the
// diagonal; Build() merges duplicate pairs (summed) and writes a compressed column matrix of the
// UPPER triangle (what CHOLMOD and Eigen's Simplicial* read) with 64-bit indices. Memory: 8 b^2
// bytes per node and per pair plus the output. Units are the caller's (N/m for translations).
#include "jampack/core/types.h"

#include <Eigen/Sparse>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace jampack {

// Sparse symmetric matrices of the stiffness module: column-major, 64-bit indices (so that the
// factor of an N = 1e6 packing still indexes), upper triangle unless stated.
using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, std::int64_t>;

class BlockAssembler {
 public:
  // block_size b >= 1; node_block[i] = block index of node i in [0, number of blocks), or -1 to
  // leave node i out. Block indices must be distinct (Error otherwise).
  BlockAssembler(int block_size, std::vector<std::int64_t> node_block);

  int block_size() const { return b_; }
  std::size_t nodes() const { return node_block_.size(); }
  std::size_t blocks() const { return n_blocks_; }       // nodes kept
  std::size_t rows() const { return n_blocks_ * static_cast<std::size_t>(b_); }
  std::int64_t block_of(std::size_t node) const { return node_block_[node]; }

  // Adds the interaction of nodes i != j:  A_ii += kii, A_jj += kjj, A_ij += kij, A_ji += kij^T
  // (each b x b; kii and kjj must be symmetric). Blocks touching a left-out node are dropped.
  void AddPair(std::size_t i, std::size_t j, const Eigen::Ref<const Eigen::MatrixXd>& kii,
               const Eigen::Ref<const Eigen::MatrixXd>& kij, const Eigen::Ref<const Eigen::MatrixXd>& kjj);
  // A central (frictionless) pair with 3 x 3 block K on the translational rows (the first three
  // of each block): A_ii += K, A_jj += K, A_ij = A_ji += -K. K symmetric.
  void AddCentralPair(std::size_t i, std::size_t j, const Mat3& k);
  // A_ii += k (b x b, symmetric): e.g. an on-site spring or a shift.
  void AddDiagonal(std::size_t i, const Eigen::Ref<const Eigen::MatrixXd>& k);

  // The upper triangle of the assembled matrix, rows() x rows(), compressed, sorted indices,
  // every structurally present entry stored (also exact zeros, so the pattern follows the
  // contact network only).
  SparseMatrix BuildUpper() const;

 private:
  int b_;
  std::size_t n_blocks_ = 0;
  std::vector<std::int64_t> node_block_;
  std::vector<double> diag_;                 // n_blocks * b * b, column-major blocks
  std::vector<std::int64_t> off_row_, off_col_;  // block row < block col
  std::vector<double> off_val_;              // b * b per entry, column-major, block (row, col)
};

// The full symmetric matrix (both triangles) from its upper triangle, for dense checks.
SparseMatrix FullFromUpper(const SparseMatrix& upper);

}  // namespace jampack
