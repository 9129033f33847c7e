// Linear assignment, shared by stroke extraction (corner bridges) and scoring (mask IoU).
#pragma once

#include <vector>

namespace shufa::math {

/// Assignment maximizing the total score of a rows x cols matrix (rectangular allowed);
/// result[r] is the column given to row r, or -1. Throws std::invalid_argument on ragged
/// rows or non-finite scores.
std::vector<int> maximizeAssignment(const std::vector<std::vector<double>>& score);

}  // namespace shufa::math
