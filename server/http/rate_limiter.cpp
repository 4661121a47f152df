#include "server/http/rate_limiter.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace campos::server {

bool RateLimitOptions::IsValid(std::string* error) const {
  if (!std::isfinite(per_second) || per_second < 0) {
    *error = "the rate limit must be a finite number >= 0 (requests per second; 0: none)";
    return false;
  }
  if (per_second > 0 && (!std::isfinite(burst) || burst < 1)) {
    *error = "the rate limit's burst must be at least 1 request";
    return false;
  }
  if (max_clients < 1) {
    *error = "the rate limiter must remember at least one client";
    return false;
  }
  return true;
}

RateLimiter::RateLimiter(RateLimitOptions options) : options_(options) {
  overflow_.tokens = options_.burst;
}

void RateLimiter::Refill(Bucket* bucket, Clock::time_point now) const {
  double elapsed = std::chrono::duration<double>(now - bucket->updated).count();
  if (elapsed > 0) {
    bucket->tokens = std::min(options_.burst, bucket->tokens + elapsed * options_.per_second);
    bucket->updated = now;
  }
}

void RateLimiter::Prune(Clock::time_point now) {
  // A full bucket carries no state: forgetting it changes no answer.
  for (auto it = buckets_.begin(); it != buckets_.end();) {
    Refill(&it->second, now);
    it = it->second.tokens >= options_.burst ? buckets_.erase(it) : std::next(it);
  }
}

bool RateLimiter::Allow(std::string_view client, Clock::time_point now,
                        Clock::duration* retry_after) {
  if (!enabled()) return true;
  MutexLock lock(&mutex_);
  auto it = buckets_.find(std::string(client));
  Bucket* bucket = nullptr;
  if (it != buckets_.end()) {
    bucket = &it->second;
    Refill(bucket, now);
  } else {
    if (buckets_.size() >= options_.max_clients) Prune(now);
    if (buckets_.size() < options_.max_clients) {
      bucket = &buckets_.emplace(std::string(client), Bucket{options_.burst, now}).first->second;
    } else {
      bucket = &overflow_;
      Refill(bucket, now);
    }
  }
  if (bucket->tokens >= 1) {
    bucket->tokens -= 1;
    return true;
  }
  double wait_s = (1 - bucket->tokens) / options_.per_second;
  *retry_after = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait_s));
  return false;
}

std::size_t RateLimiter::clients() const {
  MutexLock lock(&mutex_);
  return buckets_.size();
}

std::string RateLimitKey(std::string_view address) {
  constexpr std::string_view kMapped = "::ffff:";
  if (address.find(':') == std::string_view::npos) return std::string(address);  // IPv4
  if (address.size() > kMapped.size() && address.substr(0, kMapped.size()) == kMapped &&
      address.find('.') != std::string_view::npos) {
    return std::string(address.substr(kMapped.size()));
  }
  if (std::size_t zone = address.find('%'); zone != std::string_view::npos) {
    address = address.substr(0, zone);
  }
  // Expand "::" so that the first four groups can be read off.
  std::string groups[8];
  std::size_t count = 0;
  std::size_t gap = address.find("::");
  auto split = [](std::string_view part, std::string* out, std::size_t max) {
    std::size_t n = 0;
    while (!part.empty() && n < max) {
      std::size_t colon = part.find(':');
      out[n++] = std::string(part.substr(0, colon));
      if (colon == std::string_view::npos) break;
      part.remove_prefix(colon + 1);
    }
    return n;
  };
  if (gap == std::string_view::npos) {
    count = split(address, groups, 8);
  } else {
    std::string head[8];
    std::string tail[8];
    std::size_t h = split(address.substr(0, gap), head, 8);
    std::size_t t = split(address.substr(gap + 2), tail, 8);
    if (h + t > 8) return std::string(address);
    for (std::size_t i = 0; i < h; ++i) groups[i] = head[i];
    for (std::size_t i = h; i < 8 - t; ++i) groups[i] = "0";
    for (std::size_t i = 0; i < t; ++i) groups[8 - t + i] = tail[i];
    count = 8;
  }
  if (count < 4) return std::string(address);
  return groups[0] + ":" + groups[1] + ":" + groups[2] + ":" + groups[3] + "::/64";
}

}  // namespace campos::server
