#include "server/demo.hpp"

#include <filesystem>
#include <optional>
#include <string_view>

#include "engine/calib/import.hpp"
#include "server/ingest/frame_source.hpp"
#include "server/ingest/source_url.hpp"

namespace campos::server {

// Generated from tests/data/calib/pets2009 (server/CMakeLists.txt).
std::optional<std::string_view> DemoFile(std::string_view path);

namespace {

constexpr double kDemoSimulatedRangeM = 25;

// Moves a calibration's world frame: a point at X in the old frame is at X + offset in the new.
// X_c = R X_w + t = R (X_w' - d) + t, so t' = t - R d.
engine::calib::Calibration Shifted(engine::calib::Calibration c, const Eigen::Vector3d& offset) {
  c.camera.translation -= c.camera.rotation * offset;
  return c;
}

}  // namespace

engine::Result<DemoSummary> SetUpDemo(api::CameraRepository* cameras,
                                      api::CalibrationRepository* calibrations,
                                      const std::string& pets_video) {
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
    auto made = cameras->Create(create);
    if (!made.ok()) return made.status();
    auto cal = calibrations->Add(made->id, (*scene)->calibration(c), "simulator", "", true);
    if (!cal.ok()) return cal.status();
    ++summary.cameras;
  }
  std::error_code ec;
  if (pets_video.empty() || !std::filesystem::exists(pets_video, ec)) {
    summary.pets_note = "PETS 2009 View_001 not found at '" + pets_video +
                        "' (scripts/fetch-vtest fetches it): the demo has simulated cameras only";
    return summary;
  }
  auto xml = DemoFile("View_001.xml");
  if (!xml) return engine::Internal("the embedded View_001.xml is missing");
  auto imported = engine::calib::ImportTsaiXml(std::string(*xml), "View_001.xml");
  if (!imported.ok()) return imported.status();
  api::CameraCreate create;
  create.name = "pets-view001";
  create.url = "file://" + std::filesystem::absolute(pets_video, ec).string() + "?loop=1";
  create.description =
      "PETS 2009 S2L1 View_001 (real video, looping), its published calibration moved 45 m east "
      "and 15 m north of the simulated site";
  auto made = cameras->Create(create);
  if (!made.ok()) return made.status();
  auto cal = calibrations->Add(made->id, Shifted(*imported, {45, 15, 0}), "tsai", "", true);
  if (!cal.ok()) return cal.status();
  ++summary.cameras;
  summary.pets = true;
  return summary;
}

}  // namespace campos::server
