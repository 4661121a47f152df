// Waiting for a condition in a test. Timings never gate a test: the limits are generous, and a
// test fails only when the condition never holds. Thread-safe (no state).
#pragma once

#include <chrono>
#include <thread>

namespace campos::testing {

// Asks `done` every `poll` until it holds (true) or `limit` has passed (false, after asking it
// one last time). The default limit is generous: it is waited out only by a failing test.
template <typename Predicate>
bool WaitFor(Predicate&& done,
             std::chrono::steady_clock::duration limit = std::chrono::seconds(180),
             std::chrono::steady_clock::duration poll = std::chrono::milliseconds(5)) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(poll);
  }
  return done();
}

}  // namespace campos::testing
