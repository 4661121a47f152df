// The demo site as fusion's coverage model sees it: the real PETS 2009 camera, 45 m east and
// 15 m north of the simulated yard, is the only camera that can see its own area, so that the
// people only it tracks are reported. The simulated cameras' images reach that far along their
// ground, just under their horizon; their range (25 m, options.max_range_m) ends past their
// yard.
#include "server/cli/demo.hpp"

#include <cstdio>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "api/calibration_json.hpp"
#include "engine/calib/import.hpp"
#include "engine/fuse/coverage.hpp"
#include "tests/support/memory_calibration_repository.hpp"
#include "tests/support/memory_camera_repository.hpp"
#include "tests/support/memory_site_repository.hpp"
#include "tests/support/read_file.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/test_paths.hpp"

namespace campos::server::cli {
namespace {

TEST(DemoSite, OnlyThePetsCameraCoversThePetsArea) {
  testing::TempDir dir;
  const std::string video = dir.File("View_001.avi");  // SetUpDemo only checks that it exists
  std::ofstream(video) << "x";
  testing::MemoryCameraRepository cameras;
  testing::MemoryCalibrationRepository calibrations(&cameras);
  auto demo = SetUpDemo(&cameras, &calibrations, nullptr, video);
  ASSERT_TRUE(demo.ok()) << demo.status().ToString();
  ASSERT_TRUE(demo->pets);
  auto list = cameras.List();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 5u);

  const engine::fuse::CoverageOptions options;
  // With a person's middle inside the image as the only test, and no range, as before.
  engine::fuse::CoverageOptions any_size;
  any_size.min_person_px = 1;
  std::vector<engine::fuse::CameraCoverage> simulated;
  std::vector<engine::fuse::CameraCoverage> simulated_before;
  std::optional<engine::fuse::CameraCoverage> pets;
  for (const api::Camera& c : *list) {
    auto active = calibrations.Active(c.id);
    ASSERT_TRUE(active.ok()) << c.name;
    const engine::fuse::CameraCoverage view(active->calibration, c.options.max_range_m, options);
    if (c.name == "pets-view001") {
      pets.emplace(view);
    } else {
      simulated.push_back(view);
      simulated_before.emplace_back(active->calibration, 0, any_size);
    }
  }
  ASSERT_TRUE(pets.has_value());
  ASSERT_EQ(simulated.size(), 4u);

  // Every point of a 0.5 m grid over the PETS area that its camera sees. The yard is
  // [0, 20] x [0, 15] m and its cameras stand up to a few metres outside it; the PETS view's near
  // edge reaches to within 3 m of the yard, where both may see.
  int seen_by_pets = 0;
  int far_from_yard = 0;
  int vetoed_before = 0;
  for (double x = 20; x <= 110; x += 0.5) {
    for (double y = -10; y <= 80; y += 0.5) {
      const Eigen::Vector2d xy(x, y);
      if (!pets->Sees(xy)) continue;
      ++seen_by_pets;
      if (x < 26) continue;
      ++far_from_yard;
      vetoed_before += engine::fuse::CountSeeing(simulated_before, xy) > 0;
      EXPECT_EQ(engine::fuse::CountSeeing(simulated, xy), 0)
          << "a simulated camera counts as seeing (" << x << ", " << y << ")";
      if (::testing::Test::HasFailure()) return;
    }
  }
  // The PETS view covers some hundreds of square metres, nearly all of it far from the yard.
  EXPECT_GT(seen_by_pets, 1000);
  EXPECT_GT(far_from_yard, seen_by_pets * 9 / 10);
  // Before, the simulated cameras counted as seeing most of it.
  EXPECT_GT(vetoed_before, far_from_yard / 2);
  std::printf(
      "PETS sees %d grid points, %d of them 26 m or more east; without the pixel test "
      "simulated cameras saw %d of those\n",
      seen_by_pets, far_from_yard, vetoed_before);
}

// The demo ships its site: the yard's outline and the simulator's plan of it, and the ground the
// PETS camera usefully sees as a second area, beside the yard, not over it. An operator's site
// is never replaced.
TEST(DemoSite, ShipsTheYardsOutlineAndPlan) {
  testing::TempDir dir;
  const std::string video = dir.File("View_001.avi");
  std::ofstream(video) << "x";
  testing::MemoryCameraRepository cameras;
  testing::MemoryCalibrationRepository calibrations(&cameras);
  testing::MemorySiteRepository site;
  ASSERT_TRUE(SetUpDemo(&cameras, &calibrations, &site, video).ok());
  auto got = site.Get();
  ASSERT_TRUE(got.ok());
  ASSERT_EQ(got->areas.size(), 2u);
  const std::vector<std::array<double, 2>> yard = {{0, 0}, {20, 0}, {20, 15}, {0, 15}};
  EXPECT_EQ(got->areas[0].outline_m, yard);
  double min_x = 1e9;
  for (const auto& p : got->areas[1].outline_m) min_x = std::min(min_x, p[0]);
  EXPECT_GT(min_x, 20) << "the PETS area lies east of the yard";
  EXPECT_GE(got->areas[1].outline_m.size(), 4u);
  // The plan covers the yard and its 10 m margin at 20 px a metre; its image is a PNG.
  ASSERT_TRUE(got->plan);
  EXPECT_NEAR(got->plan->metres_per_px, 0.05, 1e-3);
  EXPECT_NEAR(got->plan->anchor_m[0], -10, 0.05);
  EXPECT_NEAR(got->plan->anchor_m[1], 25, 0.05);
  EXPECT_NEAR(got->plan->width_px * got->plan->metres_per_px, 40, 0.1);
  auto png = site.PlanPng();
  ASSERT_TRUE(png.ok());
  EXPECT_EQ(png->substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));

  // A second demo start (cameras exist) and an operator's own site: neither is touched.
  testing::MemoryCameraRepository other_cameras;
  testing::MemoryCalibrationRepository other_calibrations(&other_cameras);
  testing::MemorySiteRepository operators;
  ASSERT_TRUE(operators.PutAreas({{"car park", {{0, 0}, {5, 0}, {0, 5}}}}).ok());
  ASSERT_TRUE(SetUpDemo(&other_cameras, &other_calibrations, &operators, "").ok());
  EXPECT_EQ(operators.Get()->areas.size(), 1u);
  EXPECT_FALSE(operators.Get()->plan);
}

// The binary carries View_001's calibration as numbers (demo.cpp), not the test fixture: they
// must stay what importing the published XML gives, to the last bit of every field.
TEST(DemoSite, PetsCalibrationIsTheImportedFixture) {
  auto carried = PetsView001Calibration();
  ASSERT_TRUE(carried.ok()) << carried.status().ToString();
  const std::string xml =
      testing::ReadFile(testing::TestDataDir() + "/calib/pets2009/View_001.xml");
  ASSERT_FALSE(xml.empty());
  auto imported = engine::calib::ImportTsaiXml(xml, "View_001.xml");
  ASSERT_TRUE(imported.ok()) << imported.status().ToString();
  EXPECT_EQ(api::CalibrationToJson(*carried), api::CalibrationToJson(*imported));
}

}  // namespace
}  // namespace campos::server::cli
