// Fusion's output policy on hand-made tracks: who is reported where two cameras can see, at the
// edge of coverage, while one camera misses a corroborated target, and a held copy beside a
// track the cameras agree on.
#include "engine/fuse/reporting.hpp"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace campos::engine::fuse {
namespace {

// Camera ids.
constexpr std::int64_t kCameraA = 1;
constexpr std::int64_t kCameraB = 2;
constexpr std::int64_t kCameraC = 3;

using ::testing::HasSubstr;

WorldTrack Track(long id, double x, std::vector<std::int64_t> cameras, double corroborated_s,
                 double sigma_m = 0.1, double height_m = 1.75) {
  WorldTrack t;
  t.height_m = height_m;
  t.id = id;
  t.xy_m = {x, 0};
  t.covariance_m2 = sigma_m * sigma_m * Eigen::Matrix2d::Identity();
  t.cameras = std::move(cameras);
  t.corroborated_s = corroborated_s;
  return t;
}

std::vector<long> Ids(const std::vector<WorldTrack>& tracks) {
  std::vector<long> ids;
  for (const auto& t : tracks) ids.push_back(t.id);
  return ids;
}

const double kNever = std::nan("");
// Two cameras see everything left of x = 10, one camera the rest.
const CoverageFn kCoverage = [](const Eigen::Vector2d& xy) { return xy.x() < 10 ? 2 : 1; };

TEST(Reporting, OneCameraWhereTwoCanSeeIsNotReported) {
  const std::vector<WorldTrack> tracks = {
      Track(1, 0, {kCameraA, kCameraB}, 5.0),  // agreed
      Track(2, 3, {kCameraA}, kNever),         // one camera, never corroborated: dropped
      Track(3, 12, {kCameraB}, kNever),        // the edge of coverage: one camera is all there is
      Track(4, 5, {}, 5.0),                    // no camera sees it now
  };
  EXPECT_THAT(Ids(SelectReported(tracks, 5.0, kCoverage, {})), ::testing::ElementsAre(1, 3));
  ReportOptions everyone;
  everyone.min_views = 1;
  EXPECT_THAT(Ids(SelectReported(tracks, 5.0, kCoverage, everyone)),
              ::testing::ElementsAre(1, 2, 3));
}

TEST(Reporting, HoldVouchesForACorroboratedTargetOneCameraMisses) {
  ReportOptions hold;
  hold.hold_s = 2.0;
  const std::vector<WorldTrack> tracks = {
      Track(1, 0, {kCameraA}, 4.0),       // two cameras 1 s ago: held
      Track(2, 4, {kCameraA}, 1.0),       // 4 s ago: beyond the hold
      Track(3, 7, {kCameraA}, 4.5, 0.5),  // held, but placed too loosely
  };
  EXPECT_THAT(Ids(SelectReported(tracks, 5.0, kCoverage, hold)), ::testing::ElementsAre(1));
  ReportOptions no_hold;
  no_hold.hold_s = 0;
  EXPECT_TRUE(SelectReported(tracks, 5.0, kCoverage, no_hold).empty());
}

TEST(Reporting, WhatOneCameraAloneReportsMustHaveAPersonsHeight) {
  const std::vector<WorldTrack> tracks = {
      Track(1, 12, {kCameraB}, kNever, 0.1, 0.4),           // the edge of coverage, 0.4 m: a shadow
      Track(2, 13, {kCameraB}, kNever, 0.1, std::nan("")),  // unknown height
      Track(3, 14, {kCameraB}, kNever, 0.1, 1.8),
      Track(4, 0, {kCameraA}, 4.5, 0.1, 2.9),            // held, 2.9 m tall
      Track(5, 1, {kCameraA, kCameraB}, 5.0, 0.1, 0.4),  // two cameras agree: no height asked
  };
  EXPECT_THAT(Ids(SelectReported(tracks, 5.0, kCoverage, {})), ::testing::ElementsAre(3, 5));
}

TEST(Reporting, AHeldCopyBesideAnAgreedTrackIsADuplicate) {
  ReportOptions hold;
  hold.hold_s = 2.0;
  const std::vector<WorldTrack> tracks = {
      Track(1, 0, {kCameraA, kCameraB}, 5.0),
      Track(2, 0.2, {kCameraC}, 4.5),  // 0.2 m away, sigmas 0.1 each: chi2 2 < 9.21
      Track(3, 2.0, {kCameraC}, 4.5),  // 2 m away: its own target
  };
  EXPECT_THAT(Ids(SelectReported(tracks, 5.0, kCoverage, hold)), ::testing::ElementsAre(1, 3));
}

TEST(Reporting, OptionsAreChecked) {
  std::string error;
  EXPECT_TRUE(ReportOptions{}.IsValid(&error));
  ReportOptions views;
  views.min_views = 0;
  EXPECT_FALSE(views.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("min_views"));
  ReportOptions hold;
  hold.hold_s = -1;
  EXPECT_FALSE(hold.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("hold_s"));
  ReportOptions heights;
  heights.min_height_m = 2.5;
  EXPECT_FALSE(heights.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("height"));
  ReportOptions sigma;
  sigma.held_max_sigma_m = 0;
  EXPECT_FALSE(sigma.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("held_max_sigma_m"));
}

}  // namespace
}  // namespace campos::engine::fuse
