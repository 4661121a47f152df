// The per-client token buckets, on a clock the test moves by hand.
#include "server/http/rate_limiter.hpp"

#include <gtest/gtest.h>

#include <string>

namespace campos::server {
namespace {

using std::chrono::milliseconds;
using Clock = RateLimiter::Clock;

RateLimiter Limiter(double per_second, double burst, std::size_t max_clients = 65536) {
  RateLimitOptions options;
  options.per_second = per_second;
  options.burst = burst;
  options.max_clients = max_clients;
  return RateLimiter(options);
}

TEST(RateLimiterTest, ABurstThenTheSustainedRate) {
  RateLimiter limiter = Limiter(10, 3);
  const Clock::time_point t0{};
  Clock::duration wait{};
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(limiter.Allow("10.0.0.1", t0, &wait)) << i;
  EXPECT_FALSE(limiter.Allow("10.0.0.1", t0, &wait));
  EXPECT_EQ(std::chrono::duration_cast<milliseconds>(wait).count(), 100);  // one token at 10/s
  EXPECT_FALSE(limiter.Allow("10.0.0.1", t0 + milliseconds(99), &wait));
  EXPECT_TRUE(limiter.Allow("10.0.0.1", t0 + milliseconds(200), &wait));
  // Refilling stops at the burst: a long pause gives three requests, not thirty.
  const Clock::time_point later = t0 + std::chrono::seconds(3);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(limiter.Allow("10.0.0.1", later, &wait)) << i;
  EXPECT_FALSE(limiter.Allow("10.0.0.1", later, &wait));
}

TEST(RateLimiterTest, ClientsHaveTheirOwnBuckets) {
  RateLimiter limiter = Limiter(1, 1);
  Clock::duration wait{};
  EXPECT_TRUE(limiter.Allow("10.0.0.1", Clock::time_point{}, &wait));
  EXPECT_FALSE(limiter.Allow("10.0.0.1", Clock::time_point{}, &wait));
  EXPECT_TRUE(limiter.Allow("10.0.0.2", Clock::time_point{}, &wait));
  EXPECT_EQ(limiter.clients(), 2u);
}

TEST(RateLimiterTest, NoLimitAllowsEverything) {
  RateLimiter limiter = Limiter(0, 0);
  Clock::duration wait{};
  EXPECT_FALSE(limiter.enabled());
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(limiter.Allow("a", Clock::time_point{}, &wait));
  EXPECT_EQ(limiter.clients(), 0u);
}

TEST(RateLimiterTest, MemoryIsBoundedAndRefilledBucketsAreForgottenFirst) {
  RateLimiter limiter = Limiter(1, 2, /*max_clients=*/3);
  const Clock::time_point t0{};
  Clock::duration wait{};
  for (const char* c : {"a", "b", "c"}) ASSERT_TRUE(limiter.Allow(c, t0, &wait));
  // Full of clients that still owe: newcomers share the overflow bucket (burst 2).
  EXPECT_TRUE(limiter.Allow("d", t0, &wait));
  EXPECT_TRUE(limiter.Allow("e", t0, &wait));
  EXPECT_FALSE(limiter.Allow("f", t0, &wait));
  EXPECT_EQ(limiter.clients(), 3u);
  // Once their buckets have refilled they carry no state and make room.
  const Clock::time_point later = t0 + std::chrono::seconds(5);
  EXPECT_TRUE(limiter.Allow("f", later, &wait));
  EXPECT_TRUE(limiter.Allow("f", later, &wait));
  EXPECT_FALSE(limiter.Allow("f", later, &wait));  // its own bucket now
  EXPECT_EQ(limiter.clients(), 1u);
}

TEST(RateLimiterTest, OptionsAreChecked) {
  std::string error;
  EXPECT_TRUE((RateLimitOptions{}).IsValid(&error));
  EXPECT_FALSE((RateLimitOptions{-1, 1}).IsValid(&error));
  EXPECT_FALSE((RateLimitOptions{10, 0.5}).IsValid(&error));
  EXPECT_FALSE((RateLimitOptions{10, 5, 0}).IsValid(&error));
  EXPECT_TRUE((RateLimitOptions{10, 5}).IsValid(&error));
}

TEST(RateLimitKey, IPv4AsItIsAndIPv6ByItsSlash64) {
  EXPECT_EQ(RateLimitKey("192.168.1.20"), "192.168.1.20");
  EXPECT_EQ(RateLimitKey("::ffff:192.168.1.20"), "192.168.1.20");
  EXPECT_EQ(RateLimitKey("2001:db8:1:2:aaaa::1"), "2001:db8:1:2::/64");
  EXPECT_EQ(RateLimitKey("2001:db8:1:2:bbbb:cccc:dddd:eeee"), "2001:db8:1:2::/64");
  EXPECT_EQ(RateLimitKey("2001:db8::1"), "2001:db8:0:0::/64");
  EXPECT_EQ(RateLimitKey("fe80::1%eth0"), "fe80:0:0:0::/64");
  EXPECT_EQ(RateLimitKey("::1"), "0:0:0:0::/64");
}

}  // namespace
}  // namespace campos::server
