// Per-client request rate limiting for the HTTP server: one token bucket per client address.
// A bucket holds up to `burst` requests and refills at `per_second`; a request that finds it
// empty is refused and told when to come back. IPv6 clients are grouped by their /64 prefix,
// the block one host is usually given, so that a client cannot escape its bucket by cycling
// through the addresses of its own network. Thread-safe.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>
#include <string_view>
#include <unordered_map>

#include "engine/thread_annotations.hpp"

namespace campos::server {

struct RateLimitOptions {
  double per_second = 0;  // sustained requests per second per client; 0: no limit
  double burst = 0;       // requests a client may make at once; at least 1 when limiting
  // Clients remembered at most. When full, buckets that have refilled are forgotten first; a
  // new client beyond that shares one overflow bucket, so memory stays bounded.
  std::size_t max_clients = 65536;

  bool IsValid(std::string* error) const;
};

class RateLimiter {
 public:
  using Clock = std::chrono::steady_clock;

  explicit RateLimiter(RateLimitOptions options);

  bool enabled() const { return options_.per_second > 0; }

  // True when the client may make a request now (and takes one from its bucket). When not, sets
  // *retry_after to how long until it may.
  bool Allow(std::string_view client, Clock::time_point now, Clock::duration* retry_after);

  std::size_t clients() const;

 private:
  struct Bucket {
    double tokens = 0;
    Clock::time_point updated;
  };
  void Refill(Bucket* bucket, Clock::time_point now) const;
  void Prune(Clock::time_point now) REQUIRES(mutex_);

  RateLimitOptions options_;
  mutable Mutex mutex_;
  std::unordered_map<std::string, Bucket> buckets_ GUARDED_BY(mutex_);
  Bucket overflow_ GUARDED_BY(mutex_);
};

// The key of a client address for the limiter: the address itself for IPv4 (also when mapped
// into IPv6), the first four groups (/64) for IPv6. Input is Asio's text form, without a port.
std::string RateLimitKey(std::string_view address);

}  // namespace campos::server
