// InProcessScanBus: bounded (the oldest scan dropped and counted), taken at the consumer's
// deadline, and closed at once.
#include "server/live/scan_bus.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <thread>

namespace campos::server {
namespace {

using Clock = std::chrono::steady_clock;

CameraScan Scan(std::int64_t camera, double time_s) {
  CameraScan s;
  s.camera_id = camera;
  s.time_s = time_s;
  return s;
}

TEST(InProcessScanBus, AFullBusDropsItsOldestScanAndCountsIt) {
  InProcessScanBus bus(2);
  bus.Publish(Scan(1, 1.0));
  bus.Publish(Scan(2, 2.0));
  bus.Publish(Scan(1, 3.0));
  EXPECT_EQ(bus.dropped(), 1);
  std::vector<CameraScan> taken;
  EXPECT_FALSE(bus.Take(Clock::now(), &taken));
  ASSERT_EQ(taken.size(), 2u);
  EXPECT_EQ(taken[0].camera_id, 2);
  EXPECT_EQ(taken[0].time_s, 2.0);
  EXPECT_EQ(taken[1].time_s, 3.0);
  taken.clear();
  EXPECT_FALSE(bus.Take(Clock::now(), &taken));
  EXPECT_TRUE(taken.empty());  // taken once
}

TEST(InProcessScanBus, TakeWaitsForItsDeadline) {
  InProcessScanBus bus(8);
  bus.Publish(Scan(3, 1.0));
  const auto deadline = Clock::now() + std::chrono::milliseconds(50);
  std::vector<CameraScan> taken;
  EXPECT_FALSE(bus.Take(deadline, &taken));
  EXPECT_GE(Clock::now(), deadline);
  ASSERT_EQ(taken.size(), 1u);
  EXPECT_EQ(taken[0].camera_id, 3);
}

TEST(InProcessScanBus, CloseEndsAWaitingTakeWithTheLastScans) {
  InProcessScanBus bus(8);
  bus.Publish(Scan(4, 1.0));
  std::thread closer([&bus] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    bus.Close();
  });
  std::vector<CameraScan> taken;
  // An hour's deadline: only Close can end this wait.
  EXPECT_TRUE(bus.Take(Clock::now() + std::chrono::hours(1), &taken));
  closer.join();
  ASSERT_EQ(taken.size(), 1u);
  EXPECT_EQ(taken[0].camera_id, 4);
  EXPECT_TRUE(bus.Take(Clock::now() + std::chrono::hours(1), &taken));  // closed stays closed
}

}  // namespace
}  // namespace campos::server
