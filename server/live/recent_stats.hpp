// Statistics of recent frames for the status and the metrics: a window of the last values (its
// quantiles) and a rate over the last seconds. Plain values, not thread-safe: their owner's lock
// guards them.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <deque>
#include <vector>

namespace campos::server {

// The last `capacity` values, for medians and percentiles of recent frames.
class Window {
 public:
  explicit Window(std::size_t capacity) : capacity_(capacity) {}
  void Add(double v) {
    if (values_.size() < capacity_) {
      values_.push_back(v);
    } else {
      values_[next_] = v;
    }
    next_ = (next_ + 1) % capacity_;
  }
  // The q-quantile (0..1) by nearest rank; 0 when empty.
  double Quantile(double q) const {
    if (values_.empty()) return 0;
    std::vector<double> v = values_;
    auto k = static_cast<std::size_t>(std::min<double>(
        static_cast<double>(v.size() - 1), std::floor(q * static_cast<double>(v.size()))));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
  }

 private:
  std::size_t capacity_;
  std::vector<double> values_;
  std::size_t next_ = 0;
};

// Events (frames processed) per second over the last five seconds.
class RateMeter {
 public:
  using Clock = std::chrono::steady_clock;

  void Tick(Clock::time_point t) {
    times_.push_back(t);
    while (!times_.empty() && t - times_.front() > std::chrono::seconds(5)) times_.pop_front();
  }
  double PerSecond(Clock::time_point now) const {
    std::size_t n = 0;
    for (auto t : times_) n += now - t <= std::chrono::seconds(5);
    if (n < 2) return 0;
    double span = std::chrono::duration<double>(now - times_.front()).count();
    return span > 0 ? static_cast<double>(n) / std::max(span, 1.0) : 0;
  }

 private:
  std::deque<Clock::time_point> times_;
};

}  // namespace campos::server
