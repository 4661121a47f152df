// GoogleTest matchers for geometry, shared by the tests. Thread-safe (no state).
#pragma once

#include <gmock/gmock.h>

namespace campos::testing {

// An Eigen vector within `tolerance` (Euclidean distance, in the vectors' units) of `expected`.
MATCHER_P2(IsNearPoint, expected, tolerance,
           "is within " + ::testing::PrintToString(tolerance) + " of the expected point") {
  const double distance = (arg - expected).norm();
  *result_listener << "at distance " << distance;
  return distance <= tolerance;
}

}  // namespace campos::testing
