#pragma once
// Minimum-cost assignment of rows to columns (rows <= cols), the Hungarian method in its
// O(n^2 m) shortest-augmenting-path form. Hand-written because it runs per frame on the
// tracker thread: all work arrays are sized once for the largest problem, so solving
// allocates nothing (no solver in Debian's packages offers that).
#include <cstddef>
#include <vector>

namespace uvdar::pipeline {

class AssignmentSolver {
 public:
  AssignmentSolver(std::size_t max_rows, std::size_t max_cols);
  // Cost of row r, column c (row-major, `cols` per row) lives in cost(r, c) after
  // resize(); solve() writes row_to_col[r] for every row.
  void resize(std::size_t rows, std::size_t cols);
  float& cost(std::size_t r, std::size_t c) { return cost_[r * cols_ + c]; }
  void solve();
  [[nodiscard]] int row_to_col(std::size_t r) const { return row_to_col_[r]; }

 private:
  std::size_t max_rows_, max_cols_, rows_ = 0, cols_ = 0;
  std::vector<float> cost_;
  std::vector<double> u_, v_, minv_;
  std::vector<int> p_, way_, row_to_col_;
  std::vector<char> used_;
};

}  // namespace uvdar::pipeline
