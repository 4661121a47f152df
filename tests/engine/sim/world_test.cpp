// The simulated world: deterministic from the seed, and people behaving as the scene says
// (speeds, heights, no overlaps, clear of boxes, stopping, entering and leaving).
#include "engine/sim/world.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <set>

namespace campos::engine::sim {
namespace {

using ::testing::HasSubstr;

Scene Busy(std::uint32_t seed, double seconds = 60) {
  Scene s = DefaultScene(1, 8, seconds, 10, {320, 240}, seed);
  s.targets.stop_probability = 0.5;
  s.targets.min_waypoints = 1;
  s.targets.max_waypoints = 2;
  return s;
}

bool Same(const std::vector<TargetState>& a, const std::vector<TargetState>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].id != b[i].id || a[i].position_m != b[i].position_m ||
        a[i].heading_rad != b[i].heading_rad || a[i].height_m != b[i].height_m ||
        a[i].on_site != b[i].on_site) {
      return false;
    }
  }
  return true;
}

TEST(World, SameSeedSameWorldOtherSeedOtherWorld) {
  auto a = World::Simulate(Busy(3, 20));
  auto b = World::Simulate(Busy(3, 20));
  auto c = World::Simulate(Busy(4, 20));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  ASSERT_EQ(a->frame_count(), 200);
  ASSERT_EQ(b->frame_count(), 200);
  for (long k = 0; k < a->frame_count(); ++k) {
    ASSERT_TRUE(Same(a->Frame(k), b->Frame(k))) << "frame " << k;
  }
  ASSERT_EQ(a->people(), b->people());
  for (int id = 1; id <= a->people(); ++id) {
    EXPECT_EQ(a->Look(id).torso_bgr, b->Look(id).torso_bgr);
  }
  int differ = 0;
  for (long k = 0; k < a->frame_count(); ++k) differ += !Same(a->Frame(k), c->Frame(k));
  EXPECT_GT(differ, 190);
}

TEST(World, PeopleWalkAsTheSceneSays) {
  const Scene scene = Busy(11);
  auto world = World::Simulate(scene);
  ASSERT_TRUE(world.ok()) << world.status().ToString();
  const double dt = 1 / scene.fps;
  std::map<int, TargetState> last;
  std::map<int, int> still_frames;  // longest run of frames without moving, per id
  std::map<int, int> run;
  std::set<int> seen_off_site;
  double closest = 1e9;
  for (long k = 0; k < world->frame_count(); ++k) {
    const auto& people = world->Frame(k);
    ASSERT_LE(static_cast<int>(people.size()), scene.targets.count);
    for (std::size_t i = 0; i < people.size(); ++i) {
      const TargetState& p = people[i];
      if (i > 0) {
        EXPECT_LT(people[i - 1].id, p.id) << "ids increase";
      }
      EXPECT_GE(p.height_m, scene.targets.min_height_m);
      EXPECT_LE(p.height_m, scene.targets.max_height_m);
      EXPECT_EQ(p.height_m, world->Look(p.id).height_m);
      const bool inside = p.position_m.x() >= 0 && p.position_m.x() <= scene.site.size_x_m &&
                          p.position_m.y() >= 0 && p.position_m.y() <= scene.site.size_y_m;
      EXPECT_EQ(p.on_site, inside);
      if (!inside) seen_off_site.insert(p.id);
      // Never farther than 1.25 m outside the site (they enter and leave 1.2 m out).
      EXPECT_GT(p.position_m.x(), -1.25);
      EXPECT_GT(p.position_m.y(), -1.25);
      EXPECT_LT(p.position_m.x(), scene.site.size_x_m + 1.25);
      EXPECT_LT(p.position_m.y(), scene.site.size_y_m + 1.25);
      // Clear of the boxes' footprints.
      for (const StaticBox& b : scene.boxes) {
        const double yaw = b.yaw_deg * M_PI / 180;
        const Eigen::Vector2d d = p.position_m - b.centre_m;
        const double along = d.x() * std::cos(yaw) + d.y() * std::sin(yaw);
        const double across = -d.x() * std::sin(yaw) + d.y() * std::cos(yaw);
        EXPECT_FALSE(std::abs(along) < 0.5 * b.length_m + 0.25 &&
                     std::abs(across) < 0.5 * b.width_m + 0.25)
            << "person " << p.id << " inside box at frame " << k;
      }
      for (std::size_t j = 0; j < i; ++j) {
        closest = std::min(closest, (people[j].position_m - p.position_m).norm());
      }
      auto it = last.find(p.id);
      if (it != last.end()) {
        const double step = (p.position_m - it->second.position_m).norm();
        // At most 1.3 times the fastest speed, and a little for the separation pushes.
        EXPECT_LT(step, 1.3 * scene.targets.max_speed_mps * dt + 0.1) << p.id;
        run[p.id] = step < 1e-9 ? run[p.id] + 1 : 0;
        still_frames[p.id] = std::max(still_frames[p.id], run[p.id]);
      }
      last[p.id] = p;
    }
  }
  EXPECT_GT(closest, 0.5) << "people overlap";
  // People left and were replaced: more ids than slots, and newcomers came from outside.
  EXPECT_GT(world->people(), scene.targets.count + 3);
  EXPECT_GT(seen_off_site.size(), 3u);
  // Some stopped for at least min_stop_s.
  int stoppers = 0;
  for (const auto& [id, frames] : still_frames) {
    if (frames >= static_cast<int>(scene.targets.min_stop_s * scene.fps) - 1) ++stoppers;
  }
  EXPECT_GE(stoppers, 2);
}

TEST(World, HeadingFollowsTheWalk) {
  Scene scene = Busy(5, 20);
  scene.targets.stop_probability = 0;
  auto world = World::Simulate(scene);
  ASSERT_TRUE(world.ok());
  int checked = 0;
  int agree = 0;
  for (long k = 20; k + 1 < world->frame_count(); ++k) {
    for (const TargetState& p : world->Frame(k)) {
      for (const TargetState& q : world->Frame(k + 1)) {
        if (q.id != p.id) continue;
        const Eigen::Vector2d d = q.position_m - p.position_m;
        if (d.norm() < 0.05) continue;
        ++checked;
        const Eigen::Vector2d h(std::cos(q.heading_rad), std::sin(q.heading_rad));
        if (h.dot(d.normalized()) > 0.7) ++agree;
      }
    }
  }
  ASSERT_GT(checked, 500);
  EXPECT_GT(agree, 0.9 * checked);
}

TEST(World, RefusesAnInvalidScene) {
  Scene s = Busy(1);
  s.targets.min_speed_mps = 0;
  auto world = World::Simulate(s);
  ASSERT_FALSE(world.ok());
  EXPECT_THAT(world.status().message(), HasSubstr("targets.min_speed_mps"));
}

TEST(World, NoTargetsIsAnEmptyWorld) {
  Scene s = Busy(1, 2);
  s.targets.count = 0;
  auto world = World::Simulate(s);
  ASSERT_TRUE(world.ok());
  EXPECT_EQ(world->people(), 0);
  for (long k = 0; k < world->frame_count(); ++k) EXPECT_TRUE(world->Frame(k).empty());
}

TEST(World, UniformNumbersAreInRangeAndPortable) {
  std::mt19937 rng(42);
  double sum = 0;
  for (int i = 0; i < 10000; ++i) {
    const double u = UniformReal(rng, 2, 5);
    ASSERT_GE(u, 2);
    ASSERT_LT(u, 5);
    sum += u;
    const int n = UniformInt(rng, 1, 3);
    ASSERT_GE(n, 1);
    ASSERT_LE(n, 3);
  }
  EXPECT_NEAR(sum / 10000, 3.5, 0.05);
  // The premise: std::mt19937's output is fixed by the standard (the 10000th value of a default
  // seeded engine is 4123659995), and UniformReal is plain arithmetic on it.
  std::mt19937 standard;
  standard.discard(9999);
  EXPECT_EQ(standard(), 4123659995u);
  std::mt19937 again(42);
  const double first = UniformReal(again, 0, 1);
  std::mt19937 copy(42);
  const std::uint64_t a = copy() >> 5;
  const std::uint64_t b = copy() >> 6;
  EXPECT_EQ(first,
            (static_cast<double>(a) * 67108864.0 + static_cast<double>(b)) / 9007199254740992.0);
}

TEST(World, HsvToBgr) {
  EXPECT_EQ(HsvToBgr(0, 1, 1), cv::Scalar(0, 0, 255));
  EXPECT_EQ(HsvToBgr(120, 1, 1), cv::Scalar(0, 255, 0));
  EXPECT_EQ(HsvToBgr(240, 1, 1), cv::Scalar(255, 0, 0));
  EXPECT_EQ(HsvToBgr(60, 0, 0.5), cv::Scalar(127.5, 127.5, 127.5));
}

}  // namespace
}  // namespace campos::engine::sim
