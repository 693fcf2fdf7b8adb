#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "pipeline/assignment.hpp"

using uvdar::pipeline::AssignmentSolver;

TEST(Assignment, MatchesBruteForceOptimum) {
  std::mt19937 rng(7);
  AssignmentSolver solver(6, 8);
  for (int trial = 0; trial < 300; ++trial) {
    const std::size_t rows = 1 + rng() % 5, cols = rows + rng() % 3;
    std::vector<float> cost(rows * cols);
    solver.resize(rows, cols);
    for (std::size_t r = 0; r < rows; ++r)
      for (std::size_t c = 0; c < cols; ++c) solver.cost(r, c) = cost[r * cols + c] = float(rng() % 100);
    solver.solve();
    float got = 0;
    std::vector<int> used(cols, 0);
    for (std::size_t r = 0; r < rows; ++r) {
      const int c = solver.row_to_col(r);
      ASSERT_GE(c, 0);
      ASSERT_FALSE(used[std::size_t(c)]++) << "a column assigned twice";
      got += cost[r * cols + std::size_t(c)];
    }
    std::vector<int> perm(cols);
    std::iota(perm.begin(), perm.end(), 0);
    float best = 1e30f;
    do {
      float s = 0;
      for (std::size_t r = 0; r < rows; ++r) s += cost[r * cols + std::size_t(perm[r])];
      best = std::min(best, s);
    } while (std::next_permutation(perm.begin(), perm.end()));
    EXPECT_FLOAT_EQ(got, best) << "trial " << trial;
  }
}

// The case where first-come greedy association (UVDAR's AMI) goes wrong: row 0 grabs the
// column row 1 needs.
TEST(Assignment, BeatsGreedyOnCrossedPairs) {
  AssignmentSolver solver(2, 2);
  solver.resize(2, 2);
  solver.cost(0, 0) = 1;
  solver.cost(0, 1) = 2;
  solver.cost(1, 0) = 1.5f;
  solver.cost(1, 1) = 100;
  solver.solve();
  EXPECT_EQ(solver.row_to_col(0), 1);
  EXPECT_EQ(solver.row_to_col(1), 0);
}
