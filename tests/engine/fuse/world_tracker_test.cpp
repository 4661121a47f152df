// Fusion across cameras on hand-built scenes with exact truth: overlap, hand-off without overlap,
// two targets crossing, a camera that goes dark, two people close together seen by two cameras.
#include "engine/fuse/world_tracker.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace campos::engine::fuse {
namespace {

// Camera ids.
constexpr std::int64_t kA = 1;
constexpr std::int64_t kB = 2;

WorldObservation Obs(double t, std::int64_t cam, long local, Eigen::Vector2d xy,
                     double sigma = 0.05, double height = 1.75, double width = 0.5) {
  WorldObservation o;
  o.time_s = t;
  o.camera_id = cam;
  o.local_track_id = local;
  o.xy_m = xy;
  o.covariance_m2 = Eigen::Matrix2d::Identity() * sigma * sigma;
  o.height_m = height;
  o.width_m = width;
  return o;
}

// Scans grouped by camera at each time; each camera sees the targets listed for it.
struct Scene {
  double fps = 10;
  std::mt19937 rng{5};
  std::normal_distribution<double> noise{0, 0.08};
  Eigen::Vector2d Noisy(Eigen::Vector2d p) { return p + Eigen::Vector2d(noise(rng), noise(rng)); }
};

TEST(WorldTracker, TwoCamerasSeeingOnePersonMakeOneTrack) {
  WorldTracker w({});
  Scene s;
  for (int k = 0; k < 50; ++k) {
    const double t = k / s.fps;
    const Eigen::Vector2d truth(1.2 * t, 2.0);
    w.AddScan({Obs(t, kA, 7, s.Noisy(truth))});
    w.AddScan({Obs(t, kB, 3, s.Noisy(truth))});
    auto tracks = w.Tracks(t);
    if (k >= 2) {
      ASSERT_EQ(tracks.size(), 1u) << "frame " << k;
      EXPECT_EQ(tracks[0].id, 1);
      EXPECT_LT((tracks[0].xy_m - truth).norm(), 0.25);
      EXPECT_THAT(tracks[0].cameras, ::testing::ElementsAre(kA, kB));
    }
  }
  auto last = w.Tracks(49 / s.fps);
  EXPECT_NEAR(last[0].velocity_mps.x(), 1.2, 0.2);
  // Fusing two views narrows the covariance below one view's.
  EXPECT_LT(last[0].covariance_m2.trace(), 2 * (0.05 * 0.05 + 0.15 * 0.15));
  EXPECT_EQ(w.stats().tracks_confirmed, 1);
}

TEST(WorldTracker, CorroboratedWhenTwoCamerasSeeItTogether) {
  WorldTracker w({});
  // Camera a alone for a second: never corroborated.
  for (int k = 0; k < 10; ++k) w.AddScan({Obs(k / 10.0, kA, 1, {0.1 * k, 0})});
  auto alone = w.Tracks(0.9);
  ASSERT_EQ(alone.size(), 1u);
  EXPECT_TRUE(std::isnan(alone[0].corroborated_s));
  // Then b too, at 1.0 and 1.1 s; then a alone again. "Together" is within seen_window_s
  // (0.25 s) of each other, so a's updates at 1.2 and 1.3 s still count; 1.4 s does not.
  for (int k = 10; k < 12; ++k) {
    w.AddScan({Obs(k / 10.0, kA, 1, {0.1 * k, 0})});
    w.AddScan({Obs(k / 10.0, kB, 4, {0.1 * k, 0})});
  }
  for (int k = 12; k < 15; ++k) w.AddScan({Obs(k / 10.0, kA, 1, {0.1 * k, 0})});
  auto later = w.Tracks(1.4);
  ASSERT_EQ(later.size(), 1u);
  EXPECT_NEAR(later[0].corroborated_s, 1.3, 1e-9);
  EXPECT_THAT(later[0].cameras, ::testing::ElementsAre(kA));
}

TEST(WorldTracker, HandOffWithoutOverlapKeepsTheId) {
  WorldTracker w({});
  Scene s;
  long id = 0;
  // Camera a sees x < 5, camera b x > 5.6: a gap of 0.6 m where nobody sees the target.
  for (int k = 0; k < 80; ++k) {
    const double t = k / s.fps;
    const Eigen::Vector2d truth(0.1 + 1.0 * t, 0);
    if (truth.x() < 5) w.AddScan({Obs(t, kA, 1, s.Noisy(truth))});
    if (truth.x() > 5.6) w.AddScan({Obs(t, kB, 9, s.Noisy(truth))});
    auto tracks = w.Tracks(t);
    if (k == 10) id = tracks.at(0).id;
    if (k > 10) {
      ASSERT_EQ(tracks.size(), 1u) << "frame " << k;
      EXPECT_EQ(tracks[0].id, id) << "frame " << k;
    }
  }
  EXPECT_EQ(w.stats().tracks_confirmed, 1);
}

TEST(WorldTracker, TwoTargetsCrossingKeepTheirIds) {
  WorldTracker w({});
  Scene s;
  std::map<long, double> start_y;  // id -> which side it came from
  for (int k = 0; k < 60; ++k) {
    const double t = k / s.fps;
    const Eigen::Vector2d p(-3 + 1.0 * t, -1.5 + 0.5 * t);  // crosses q at t = 3
    const Eigen::Vector2d q(-3 + 1.0 * t, 1.5 - 0.5 * t);
    w.AddScan({Obs(t, kA, 1, s.Noisy(p)), Obs(t, kA, 2, s.Noisy(q), 0.05, 1.62)});
    w.AddScan({Obs(t, kB, 5, s.Noisy(p)), Obs(t, kB, 6, s.Noisy(q), 0.05, 1.62)});
    for (const auto& tr : w.Tracks(t)) {
      if (k == 5) start_y[tr.id] = tr.xy_m.y();
      if (k == 59) {
        // After crossing, the one that started low is high.
        ASSERT_TRUE(start_y.count(tr.id));
        EXPECT_EQ(start_y[tr.id]<0, tr.xy_m.y()> 0) << tr.id;
      }
    }
  }
  EXPECT_EQ(w.stats().tracks_confirmed, 2);
}

TEST(WorldTracker, ACameraThatGoesDarkLeavesTheOtherTrackingAndTracksEndWhenNoneSees) {
  WorldTracker w({});
  Scene s;
  for (int k = 0; k < 40; ++k) {
    const double t = k / s.fps;
    const Eigen::Vector2d truth(0.5 * t, 1);
    if (k < 20) w.AddScan({Obs(t, kA, 1, s.Noisy(truth))});  // a goes dark at k = 20
    w.AddScan({Obs(t, kB, 4, s.Noisy(truth))});
    auto tracks = w.Tracks(t);
    if (k > 2) {
      ASSERT_EQ(tracks.size(), 1u);
      EXPECT_EQ(tracks[0].id, 1);
      if (k > 25) {
        EXPECT_THAT(tracks[0].cameras, ::testing::ElementsAre(kB));
      }
    }
  }
  EXPECT_EQ(w.Tracks(3.9 + 1.9).size(), 1u);  // within max_gap_s: kept (predicted)
  EXPECT_TRUE(w.Tracks(3.9 + 2.5).empty());
  EXPECT_EQ(w.stats().tracks_ended, 1);
}

TEST(WorldTracker, TwoPeopleCloseTogetherSeenByTwoCamerasStayTwo) {
  WorldTracker w({});
  Scene s;
  s.noise = std::normal_distribution<double>(0, 0.04);
  for (int k = 0; k < 40; ++k) {
    const double t = k / s.fps;
    const Eigen::Vector2d p(0.8 * t, 0);
    const Eigen::Vector2d q(0.8 * t, 0.6);  // walking side by side, 0.6 m apart
    w.AddScan({Obs(t, kA, 1, s.Noisy(p), 0.04, 1.80), Obs(t, kA, 2, s.Noisy(q), 0.04, 1.60)});
    w.AddScan({Obs(t, kB, 1, s.Noisy(q), 0.04, 1.60), Obs(t, kB, 2, s.Noisy(p), 0.04, 1.80)});
    if (k > 3) {
      auto tracks = w.Tracks(t);
      ASSERT_EQ(tracks.size(), 2u) << "frame " << k;
      EXPECT_GT((tracks[0].xy_m - tracks[1].xy_m).norm(), 0.4);
    }
  }
  EXPECT_EQ(w.stats().tracks_confirmed, 2);
}

TEST(WorldTracker, OneCamerasObservationsNeverMerge) {
  WorldTracker w({});
  // Two observations of one camera 0.2 m apart: two targets, not one.
  for (int k = 0; k < 5; ++k) {
    w.AddScan({Obs(k * 0.1, kA, 1, {0, 0}), Obs(k * 0.1, kA, 2, {0.2, 0})});
  }
  EXPECT_EQ(w.Tracks(0.4).size(), 2u);
}

WorldObservation Classed(WorldObservation o, ObjectClass cls) {
  o.cls = cls;
  return o;
}

// A person and a car at one place: camera b's car never joins camera a's person track (nor is
// merged into it), while b's person does; unknown observations go with either.
TEST(WorldTracker, AssociatesOnlyCompatibleClasses) {
  WorldTracker w({});
  long person_id = 0;
  for (int k = 0; k < 20; ++k) {
    const double t = k / 10.0;
    const Eigen::Vector2d p(0.5 * t, 1.0);
    w.AddScan({Classed(Obs(t, kA, 1, p), ObjectClass::kPerson)});
    // Camera b: a car where the person is, slowly drifting off; from the second half b sees the
    // person too, unknown (a motion box).
    const Eigen::Vector2d car = p + Eigen::Vector2d(0.05, 0.3 * t);
    if (k < 10) {
      w.AddScan({Classed(Obs(t, kB, 5, car), ObjectClass::kCar)});
    } else {
      w.AddScan({Classed(Obs(t, kB, 5, car), ObjectClass::kCar),
                 Classed(Obs(t, kB, 6, p), ObjectClass::kUnknown)});
    }
    auto tracks = w.Tracks(t);
    if (k >= 2 && k < 10) {
      ASSERT_EQ(tracks.size(), 2u) << "frame " << k;
      EXPECT_NE(tracks[0].cls, tracks[1].cls);
      for (const auto& tr : tracks) {
        EXPECT_THAT(tr.cameras, ::testing::ElementsAre(tr.cls == ObjectClass::kPerson ? kA : kB));
        if (tr.cls == ObjectClass::kPerson) person_id = tr.id;
      }
    }
  }
  // The unknown observations joined the person; the car is still a car.
  auto tracks = w.Tracks(1.9);
  std::vector<WorldTrack> persons;
  for (const auto& tr : tracks) {
    if (tr.cls == ObjectClass::kPerson) persons.push_back(tr);
  }
  ASSERT_EQ(persons.size(), 1u);
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(persons[0].id, person_id);
  EXPECT_THAT(persons[0].cameras, ::testing::ElementsAre(kA, kB));
  EXPECT_EQ(w.stats().merged, 0);
}

// A track's class is the most voted one; unknown observations do not vote, and once classified
// it takes no observation of another class, even from the local track bound to it.
TEST(WorldTracker, ClassIsTheVoteOfItsObservations) {
  WorldTracker w({});
  const ObjectClass seq[] = {ObjectClass::kUnknown, ObjectClass::kUnknown, ObjectClass::kPerson,
                             ObjectClass::kUnknown, ObjectClass::kPerson};
  for (int k = 0; k < 5; ++k) {
    const double t = k / 10.0;
    w.AddScan({Classed(Obs(t, kA, 1, {0.3 * t, 0}), seq[k])});
    auto tracks = w.Tracks(t);
    if (k == 0) continue;  // tentative
    ASSERT_EQ(tracks.size(), 1u) << "scan " << k;
    EXPECT_EQ(tracks[0].cls, k < 2 ? ObjectClass::kUnknown : ObjectClass::kPerson) << "scan " << k;
  }
  // The image track now says bicycle: a new world track, not the person's.
  w.AddScan({Classed(Obs(0.5, kA, 1, {0.15, 0}), ObjectClass::kBicycle)});
  w.AddScan({Classed(Obs(0.6, kA, 1, {0.18, 0}), ObjectClass::kBicycle)});
  auto tracks = w.Tracks(0.6);
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(tracks[0].cls, ObjectClass::kPerson);
  EXPECT_EQ(tracks[1].cls, ObjectClass::kBicycle);
  EXPECT_EQ(w.stats().rebound, 1);
}

TEST(WorldTracker, OutOfOrderScansAreDroppedAndCounted) {
  WorldTracker w({});
  w.AddScan({Obs(1.0, kA, 1, {0, 0})});
  w.AddScan({Obs(0.5, kB, 1, {0, 0})});
  EXPECT_EQ(w.stats().out_of_order, 1);
}

TEST(WorldTracker, InvalidOptionsSayWhy) {
  FusionOptions o;
  o.weights.alpha = 0.9;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("sum to 1"));
  o = {};
  o.tentative_gap_s = 5;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("tentative_gap_s"));
  EXPECT_TRUE(FusionOptions{}.IsValid(&why));
}

TEST(Similarity, ThePapersTermsBehave) {
  TargetShape a{{0, 0}, 0.5, 1.8};
  EXPECT_DOUBLE_EQ(Similarity(a, a, {}), 1.0);
  TargetShape far{{3, 4}, 0.5, 1.8};
  EXPECT_LT(PositionSimilarity(a, far), 0.05);
  TargetShape child{{0, 0}, 0.35, 1.1};
  EXPECT_LT(HeightSimilarity(a, child), 0.9);
  EXPECT_LT(SizeSimilarity(a, child), HeightSimilarity(a, child));
  TargetShape unknown{{0, 0}, std::nan(""), std::nan("")};
  EXPECT_DOUBLE_EQ(HeightSimilarity(a, unknown), 0.5);
}

}  // namespace
}  // namespace campos::engine::fuse
