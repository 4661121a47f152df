#include "server/cli/demo.hpp"

#include <filesystem>
#include <optional>
#include <string_view>

#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "api/calibration_json.hpp"
#include "api/source_url.hpp"
#include "engine/fuse/coverage.hpp"
#include "engine/sim/plan.hpp"
#include "server/live/ingest/frame_source.hpp"

namespace campos::server::cli {

namespace {

// PETS 2009 S2L1 View_001's published Tsai calibration (View_001.xml of the PETS 2009 benchmark
// data, University of Reading; free for research with acknowledgement of PETS 2009), as
// `campos calibration import --tsai View_001.xml` writes it in our calibration JSON
// (api/calibration_json.hpp): the binary carries these numbers, not the test fixture. The test
// DemoSite.PetsCalibrationIsTheImportedFixture checks that they are what importing
// tests/data/calib/pets2009/View_001.xml gives.
constexpr std::string_view kPetsView001Calibration = R"json({
  "version": 1,
  "source": "tsai View_001.xml",
  "image_size": {
    "width": 768,
    "height": 576
  },
  "intrinsics": {
    "fx": 1185.0013005117698,
    "fy": 1194.6060867526883,
    "cx": 324.22149053,
    "cy": 282.56650051,
    "skew": 0.0
  },
  "distortion": {
    "model": "tsai",
    "k1": 0.1577201186065001,
    "k2": 0.0,
    "p1": 0.0,
    "p2": 0.0,
    "k3": 0.0
  },
  "camera_from_world": {
    "rotation": [
      [
        0.5695786714284309,
        -0.8203123526929572,
        -0.05165056701691645
      ],
      [
        -0.2616077659883548,
        -0.12135625670168282,
        -0.9575145094117046
      ],
      [
        0.7791928604834657,
        0.5588920315934919,
        -0.283722017462328
      ]
    ],
    "translation_m": [
      0.82873214225,
      -3.1754796051,
      35.469298547
    ]
  },
  "ground_z_m": 0.0
})json";

constexpr double kDemoSimulatedRangeM = 25;

// Moves a calibration's world frame: a point at X in the old frame is at X + offset in the new.
// X_c = R X_w + t = R (X_w' - d) + t, so t' = t - R d.
engine::calib::Calibration Shifted(engine::calib::Calibration c, const Eigen::Vector3d& offset) {
  c.camera.translation -= c.camera.rotation * offset;
  return c;
}

// The convex hull of the ground points (a 0.5 m grid, 80 m around the point under the camera) a
// camera usefully sees; empty when it sees none.
std::vector<std::array<double, 2>> UsefulGround(const engine::calib::Calibration& calibration) {
  const engine::fuse::CameraCoverage coverage(calibration, 0, engine::fuse::CoverageOptions{});
  const Eigen::Vector3d centre = calibration.camera.Centre();
  std::vector<cv::Point2f> seen;
  for (double dx = -80; dx <= 80; dx += 0.5) {
    for (double dy = -80; dy <= 80; dy += 0.5) {
      const Eigen::Vector2d p(centre.x() + dx, centre.y() + dy);
      if (coverage.Sees(p)) seen.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
  }
  std::vector<std::array<double, 2>> outline;
  if (seen.size() < 3) return outline;
  std::vector<cv::Point2f> hull;
  cv::convexHull(seen, hull, /*clockwise=*/false);
  for (const auto& p : hull)
    outline.push_back({std::round(p.x * 100) / 100, std::round(p.y * 100) / 100});
  return outline;
}

// The yard's outline and plan, stored when the site has no areas yet.
engine::Status SetUpDemoSite(api::SiteRepository* site, const engine::sim::Scene& scene,
                             const std::optional<engine::calib::Calibration>& pets) {
  if (site == nullptr) return engine::Status::Ok();
  auto existing = site->Get();
  if (!existing.ok()) return existing.status();
  if (!existing->areas.empty() || existing->plan) return engine::Status::Ok();
  std::vector<api::SiteArea> areas;
  const double w = scene.site.size_x_m, h = scene.site.size_y_m;
  areas.push_back({"yard (simulated)", {{0, 0}, {w, 0}, {w, h}, {0, h}}});
  if (pets) {
    auto ground = UsefulGround(*pets);
    if (ground.size() >= 3) areas.push_back({"PETS 2009 View_001's ground", std::move(ground)});
  }
  if (auto put = site->PutAreas(areas); !put.ok()) return put.status();
  const engine::sim::PlanImage plan = engine::sim::RenderPlan(scene);
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", plan.bgr, png))
    return engine::Internal("cannot encode the yard's plan");
  api::SitePlan placed;
  placed.metres_per_px = plan.metres_per_px;
  placed.anchor_px = {0, 0};
  placed.anchor_m = {plan.top_left_m.x(), plan.top_left_m.y()};
  placed.width_px = plan.bgr.cols;
  placed.height_px = plan.bgr.rows;
  placed.source = "the simulator's plan of sim://demo";
  auto stored = site->PutPlan(placed, std::string(png.begin(), png.end()));
  return stored.ok() ? engine::Status::Ok() : stored.status();
}

}  // namespace

engine::Result<engine::calib::Calibration> PetsView001Calibration() {
  const nlohmann::json body = nlohmann::json::parse(kPetsView001Calibration, nullptr, false);
  std::vector<api::FieldError> errors;
  auto parsed = api::ParseCalibration(body, &errors);
  if (!parsed) return engine::Internal("the demo's View_001 calibration does not parse");
  return *parsed;
}

engine::Result<DemoSummary> SetUpDemo(api::CameraRepository* cameras,
                                      api::CalibrationRepository* calibrations,
                                      api::SiteRepository* site, const std::string& pets_video) {
  DemoSummary summary;
  auto existing = cameras->List();
  if (!existing.ok()) return existing.status();
  if (!existing->empty()) {
    summary.pets_note = "the database has cameras already: no demo added";
    return summary;
  }
  auto spec = ingest::ParseSourceUrl("sim://demo");
  if (!spec.ok()) return spec.status();
  auto scene = ingest::SharedLiveScene(*spec);
  if (!scene.ok()) return scene.status();
  for (int c = 0; c < (*scene)->camera_count(); ++c) {
    const std::string name = (*scene)->camera(c).name;
    api::CameraCreate create;
    create.name = "demo-" + name;
    create.url = "sim://demo?camera=" + name;
    create.description = "simulated camera " + name + " of the demo scene (20 m x 15 m)";
    // The yard's farthest corner is 22.3 m from a camera; past it the simulated cameras look at
    // ground where the PETS camera's people walk, and which their own world leaves empty.
    create.options.max_range_m = kDemoSimulatedRangeM;
    // The motion model serves the simulator's rendered people better than the CNN, to which
    // they look less like people than real ones do (docs/benchmarks.md, the detector kinds on
    // the simulator); the PETS camera below keeps the default, hybrid.
    create.options.detector = "motion";
    auto made = cameras->Create(create);
    if (!made.ok()) return made.status();
    auto cal = calibrations->Add(made->id, (*scene)->calibration(c), "simulator", "", true);
    if (!cal.ok()) return cal.status();
    ++summary.cameras;
  }
  std::error_code ec;
  if (pets_video.empty() || !std::filesystem::exists(pets_video, ec)) {
    if (auto s = SetUpDemoSite(site, (*scene)->scene(), std::nullopt); !s.ok()) return s;
    summary.pets_note = "PETS 2009 View_001 not found at '" + pets_video +
                        "' (scripts/fetch-vtest fetches it): the demo has simulated cameras only";
    return summary;
  }
  auto imported = PetsView001Calibration();
  if (!imported.ok()) return imported.status();
  api::CameraCreate create;
  create.name = "pets-view001";
  create.url = "file://" + std::filesystem::absolute(pets_video, ec).string() + "?loop=1";
  create.description =
      "PETS 2009 S2L1 View_001 (real video, looping), its published calibration moved 45 m east "
      "and 15 m north of the simulated site";
  auto made = cameras->Create(create);
  if (!made.ok()) return made.status();
  const engine::calib::Calibration pets = Shifted(*imported, {45, 15, 0});
  auto cal = calibrations->Add(made->id, pets, "tsai", "", true);
  if (!cal.ok()) return cal.status();
  ++summary.cameras;
  summary.pets = true;
  if (auto s = SetUpDemoSite(site, (*scene)->scene(), pets); !s.ok()) return s;
  return summary;
}

}  // namespace campos::server::cli
