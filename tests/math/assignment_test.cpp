// The Hungarian assignment against hand-solved matrices and exhaustive search.
#include "math/assignment.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>

namespace shufa::math {
namespace {

using Matrix = std::vector<std::vector<double>>;

double totalOf(const Matrix& score, const std::vector<int>& assignment) {
  double total = 0;
  for (size_t r = 0; r < assignment.size(); ++r) {
    if (assignment[r] >= 0) total += score[r][assignment[r]];
  }
  return total;
}

/// Best total over every assignment that pairs min(rows, cols) rows with distinct columns.
double bruteForceBest(const Matrix& score) {
  const int rows = static_cast<int>(score.size());
  const int cols = rows == 0 ? 0 : static_cast<int>(score[0].size());
  const int unassigned_rows = std::max(0, rows - cols);
  std::vector<char> used(cols, false);
  double best = -std::numeric_limits<double>::infinity();
  std::function<void(int, int, double)> search = [&](int row, int skipped, double total) {
    if (row == rows) {
      best = std::max(best, total);
      return;
    }
    if (skipped < unassigned_rows) search(row + 1, skipped + 1, total);
    for (int col = 0; col < cols; ++col) {
      if (used[col]) continue;
      used[col] = true;
      search(row + 1, skipped, total + score[row][col]);
      used[col] = false;
    }
  };
  search(0, 0, 0);
  return best;
}

/// Every row gets a distinct real column, except exactly rows - cols rows when rows > cols.
void expectValidAssignment(const Matrix& score, const std::vector<int>& assignment) {
  const int rows = static_cast<int>(score.size());
  const int cols = rows == 0 ? 0 : static_cast<int>(score[0].size());
  ASSERT_EQ(static_cast<int>(assignment.size()), rows);
  std::set<int> columns;
  int unassigned = 0;
  for (int col : assignment) {
    if (col < 0) {
      EXPECT_EQ(col, -1);
      ++unassigned;
      continue;
    }
    EXPECT_LT(col, cols);
    EXPECT_TRUE(columns.insert(col).second) << "column " << col << " assigned twice";
  }
  EXPECT_EQ(unassigned, std::max(0, rows - cols));
}

TEST(HungarianTest, EmptyMatrix) { EXPECT_TRUE(maximizeAssignment({}).empty()); }

TEST(HungarianTest, RowsWithoutColumnsAreUnassigned) {
  EXPECT_EQ(maximizeAssignment({{}, {}}), (std::vector<int>{-1, -1}));
}

TEST(HungarianTest, SingleCell) { EXPECT_EQ(maximizeAssignment({{0.25}}), std::vector<int>{0}); }

TEST(HungarianTest, HandSolvedThreeByThree) {
  // Totals of the six permutations: 6, 11, 7, 9, 6, 5; the unique best is 4 + 5 + 2.
  const Matrix score = {{4, 1, 3}, {2, 0, 5}, {3, 2, 2}};
  EXPECT_EQ(maximizeAssignment(score), (std::vector<int>{0, 2, 1}));
}

TEST(HungarianTest, GreedyWouldFail) {
  // Greedy takes the 10 first and is left with 1 (total 11); the optimum is 9 + 9.
  const Matrix score = {{10, 9}, {9, 1}};
  EXPECT_EQ(maximizeAssignment(score), (std::vector<int>{1, 0}));
}

TEST(HungarianTest, GreedyFailsOnIoULikeMatrix) {
  // One predicted stroke overlaps two truths; greedy on the 0.6 strands row 1 at 0.
  const Matrix score = {{0.6, 0.55}, {0.5, 0.0}};
  EXPECT_EQ(maximizeAssignment(score), (std::vector<int>{1, 0}));
}

TEST(HungarianTest, WideMatrix) {
  const Matrix score = {{1, 2, 3}, {3, 2, 1}};
  EXPECT_EQ(maximizeAssignment(score), (std::vector<int>{2, 0}));
}

TEST(HungarianTest, TallMatrixLeavesRowsUnassigned) {
  const Matrix score = {{1, 3}, {2, 2}, {3, 1}};
  EXPECT_EQ(maximizeAssignment(score), (std::vector<int>{1, -1, 0}));
}

TEST(HungarianTest, TallMatrixWithGreedyTrap) {
  // Row 0 is best at column 0, but rows 1 and 2 together do better in both columns.
  // Greedy: 5 + 3 = 8; optimum 4.5 + 4.5 = 9.
  const Matrix score = {{5, 4.5}, {4.5, 0}, {0, 3}};
  const std::vector<int> assignment = maximizeAssignment(score);
  EXPECT_DOUBLE_EQ(totalOf(score, assignment), 9);
  EXPECT_EQ(assignment, (std::vector<int>{1, 0, -1}));
}

TEST(HungarianTest, NegativeScores) {
  EXPECT_EQ(maximizeAssignment({{-1, -5}, {-5, -1}}), (std::vector<int>{0, 1}));
  // A wide matrix must still assign its row, to the least bad column.
  EXPECT_EQ(maximizeAssignment({{-3, -1}}), std::vector<int>{1});
}

TEST(HungarianTest, RejectsRaggedAndNonFinite) {
  EXPECT_THROW(maximizeAssignment({{1, 2}, {3}}), std::invalid_argument);
  EXPECT_THROW(maximizeAssignment({{std::nan("")}}), std::invalid_argument);
  EXPECT_THROW(maximizeAssignment({{std::numeric_limits<double>::infinity()}}),
               std::invalid_argument);
}

TEST(AssignmentBruteForceTest, MatchesExhaustiveSearchOnRandomMatrices) {
  std::mt19937 random(20240611);
  std::uniform_int_distribution<int> size(1, 6);
  std::uniform_real_distribution<double> real(0.0, 1.0);
  std::uniform_int_distribution<int> small_integer(0, 3);  // many ties
  for (int trial = 0; trial < 600; ++trial) {
    const int rows = size(random), cols = size(random);
    Matrix score(rows, std::vector<double>(cols));
    for (auto& row : score) {
      for (double& value : row) {
        value = trial % 3 == 0   ? small_integer(random)
                : trial % 3 == 1 ? real(random)
                                 : real(random) - 0.5;
      }
    }
    const std::vector<int> assignment = maximizeAssignment(score);
    SCOPED_TRACE("trial " + std::to_string(trial) + " " + std::to_string(rows) + "x" +
                 std::to_string(cols));
    expectValidAssignment(score, assignment);
    EXPECT_NEAR(totalOf(score, assignment), bruteForceBest(score), 1e-9);
  }
}

TEST(AssignmentBruteForceTest, LargerMatrixIsValid) {
  // Too large for brute force; checks the padding and bookkeeping at realistic sizes.
  std::mt19937 random(7);
  std::uniform_real_distribution<double> real(0.0, 1.0);
  Matrix score(40, std::vector<double>(25));
  for (auto& row : score) {
    for (double& value : row) value = real(random);
  }
  expectValidAssignment(score, maximizeAssignment(score));
}

}  // namespace
}  // namespace shufa::math
