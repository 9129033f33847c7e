// Hungarian assignment (shortest augmenting paths with potentials), O(n^3).
#include "math/assignment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace shufa::math {

std::vector<int> maximizeAssignment(const std::vector<std::vector<double>>& score) {
  const int rows = static_cast<int>(score.size());
  if (rows == 0) return {};
  const int cols = static_cast<int>(score.front().size());
  for (const auto& row : score) {
    if (static_cast<int>(row.size()) != cols) {
      throw std::invalid_argument("maximizeAssignment: rows of different lengths");
    }
    for (double value : row) {
      // Infinite or NaN scores would break the potentials' arithmetic silently.
      if (!std::isfinite(value))
        throw std::invalid_argument("maximizeAssignment: non-finite score");
    }
  }
  if (cols == 0) return std::vector<int>(rows, -1);

  // Square n x n cost matrix (cost = -score). The padding is only dummy rows or only dummy
  // columns, never both, so every real row (rows <= cols) or real column (rows >= cols) is
  // assigned to a real partner and the optimum equals the rectangular optimum.
  const int n = std::max(rows, cols);
  auto cost = [&](int row, int col) {  // 1-based, as in the potentials formulation below
    if (row > rows || col > cols) return 0.0;
    return -score[row - 1][col - 1];
  };

  // Hungarian method with row/column potentials (Kuhn-Munkres, shortest augmenting path
  // form), O(n^3): adds rows one at a time, growing a Dijkstra-like tree over columns.
  const double infinity = std::numeric_limits<double>::infinity();
  std::vector<double> row_potential(n + 1, 0), col_potential(n + 1, 0);
  std::vector<int> row_of_col(n + 1, 0);  // 0 = column free; column 0 is the virtual root.
  std::vector<int> previous_col(n + 1, 0);
  for (int row = 1; row <= n; ++row) {
    row_of_col[0] = row;
    int col0 = 0;
    std::vector<double> min_slack(n + 1, infinity);
    std::vector<char> used(n + 1, false);
    do {
      used[col0] = true;
      const int row0 = row_of_col[col0];
      double delta = infinity;
      int col1 = 0;
      for (int col = 1; col <= n; ++col) {
        if (used[col]) continue;
        const double slack = cost(row0, col) - row_potential[row0] - col_potential[col];
        if (slack < min_slack[col]) {
          min_slack[col] = slack;
          previous_col[col] = col0;
        }
        if (min_slack[col] < delta) {
          delta = min_slack[col];
          col1 = col;
        }
      }
      for (int col = 0; col <= n; ++col) {
        if (used[col]) {
          row_potential[row_of_col[col]] += delta;
          col_potential[col] -= delta;
        } else {
          min_slack[col] -= delta;
        }
      }
      col0 = col1;
    } while (row_of_col[col0] != 0);
    // Flip the augmenting path back to the root.
    do {
      const int col1 = previous_col[col0];
      row_of_col[col0] = row_of_col[col1];
      col0 = col1;
    } while (col0 != 0);
  }

  std::vector<int> assignment(rows, -1);
  for (int col = 1; col <= cols; ++col) {
    const int row = row_of_col[col];
    if (row >= 1 && row <= rows) assignment[row - 1] = col - 1;
  }
  return assignment;
}

}  // namespace shufa::math
