// Optimal assignment (the Hungarian method with potentials, O(n^2 m)): given a cost matrix of
// rows x cols, pick at most one column per row and one row per column minimising the total cost
// over min(rows, cols) pairs. Used to match detections to ground truth and, later, to tracks.
#pragma once

#include <vector>

namespace campos::engine {

// `cost` is row-major, rows x cols, finite. Returns for each row its column, or -1.
std::vector<int> SolveAssignment(const std::vector<double>& cost, int rows, int cols);

}  // namespace campos::engine
