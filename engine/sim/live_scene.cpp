#include "engine/sim/live_scene.hpp"

namespace campos::engine::sim {

Result<LiveScene> LiveScene::Create(const Scene& scene) {
  auto world = World::Simulate(scene);  // validates the scene
  if (!world.ok()) return world.status();
  LiveScene live;
  live.scene_ = std::make_shared<const Scene>(scene);
  live.world_ = std::make_shared<const World>(std::move(world).value());
  const GroundTexture ground = MakeGroundTexture(scene);
  for (int c = 0; c < static_cast<int>(scene.cameras.size()); ++c) {
    auto renderer = CameraRenderer::Create(scene, c, ground);
    if (!renderer.ok()) return renderer.status();
    live.renderers_.push_back(std::make_shared<const CameraRenderer>(std::move(renderer).value()));
  }
  return live;
}

Result<int> LiveScene::CameraIndex(const std::string& name) const {
  std::string names;
  for (int c = 0; c < camera_count(); ++c) {
    if (camera(c).name == name) return c;
    names += (c == 0 ? "" : ", ") + camera(c).name;
  }
  return NotFound("no camera '" + name + "' in the scene (cameras: " + names + ")");
}

const std::vector<TargetState>& LiveScene::People(long frame) const {
  return world_->Frame(frame % world_->frame_count());
}

Result<RenderedFrame> LiveScene::Render(int camera, long frame,
                                        const RenderOptions& options) const {
  if (camera < 0 || camera >= camera_count()) {
    return OutOfRange("camera " + std::to_string(camera) + " is not in [0, " +
                      std::to_string(camera_count()) + ")");
  }
  if (frame < 0) return OutOfRange("frame numbers start at 0");
  const long k = frame % world_->frame_count();
  RenderedFrame out = renderers_[static_cast<std::size_t>(camera)]->Render(*world_, k, options);
  out.frame = frame;
  out.time_s = static_cast<double>(frame) / scene_->fps;
  return out;
}

}  // namespace campos::engine::sim
