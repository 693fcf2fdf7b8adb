#include "pipeline/assignment.hpp"

#include <limits>

namespace uvdar::pipeline {

AssignmentSolver::AssignmentSolver(std::size_t max_rows, std::size_t max_cols)
    : max_rows_(max_rows),
      max_cols_(max_cols),
      cost_(max_rows * max_cols),
      u_(max_rows + 1),
      v_(max_cols + 1),
      minv_(max_cols + 1),
      p_(max_cols + 1),
      way_(max_cols + 1),
      row_to_col_(max_rows),
      used_(max_cols + 1) {}

void AssignmentSolver::resize(std::size_t rows, std::size_t cols) {
  rows_ = rows < max_rows_ ? rows : max_rows_;
  cols_ = cols < max_cols_ ? cols : max_cols_;
}

void AssignmentSolver::solve() {
  // 1-based arrays as in the textbook formulation; column 0 is the virtual start.
  const std::size_t n = rows_, m = cols_;
  const double inf = std::numeric_limits<double>::infinity();
  std::fill(u_.begin(), u_.begin() + long(n + 1), 0.0);
  std::fill(v_.begin(), v_.begin() + long(m + 1), 0.0);
  std::fill(p_.begin(), p_.begin() + long(m + 1), 0);
  for (std::size_t i = 1; i <= n; ++i) {
    p_[0] = int(i);
    std::size_t j0 = 0;
    std::fill(minv_.begin(), minv_.begin() + long(m + 1), inf);
    std::fill(used_.begin(), used_.begin() + long(m + 1), 0);
    do {
      used_[j0] = 1;
      const std::size_t i0 = std::size_t(p_[j0]);
      double delta = inf;
      std::size_t j1 = 0;
      for (std::size_t j = 1; j <= m; ++j) {
        if (used_[j]) continue;
        const double cur = double(cost_[(i0 - 1) * cols_ + (j - 1)]) - u_[i0] - v_[j];
        if (cur < minv_[j]) { minv_[j] = cur; way_[j] = int(j0); }
        if (minv_[j] < delta) { delta = minv_[j]; j1 = j; }
      }
      for (std::size_t j = 0; j <= m; ++j) {
        if (used_[j]) { u_[std::size_t(p_[j])] += delta; v_[j] -= delta; }
        else minv_[j] -= delta;
      }
      j0 = j1;
    } while (p_[j0] != 0);
    do {
      const std::size_t j1 = std::size_t(way_[j0]);
      p_[j0] = p_[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  for (std::size_t r = 0; r < n; ++r) row_to_col_[r] = -1;
  for (std::size_t j = 1; j <= m; ++j)
    if (p_[j] != 0) row_to_col_[std::size_t(p_[j]) - 1] = int(j) - 1;
}

}  // namespace uvdar::pipeline
