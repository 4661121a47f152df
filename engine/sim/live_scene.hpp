// A simulated camera network ready to render: the scene, its world simulated over the whole
// duration, the ground texture and one renderer per camera. Frame k of camera c is rendered on
// demand, in any order, each time the same: what `campos simulate` writes, and what a future
// `sim://SCENE` camera source will read in real time (frame = elapsed time x fps).
// A live source runs forever: frame numbers past the end wrap around (frame mod frame_count()),
// so the scene loops, and its people jump back to where they were at frame 0.
//
// Immutable after Create; Render may be called from many threads at once (one capture thread a
// camera), each call allocating its own buffers.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "engine/calib/calibration.hpp"
#include "engine/sim/ground.hpp"
#include "engine/sim/renderer.hpp"
#include "engine/sim/scene.hpp"
#include "engine/sim/world.hpp"
#include "engine/status.hpp"

namespace campos::engine::sim {

class LiveScene {
 public:
  // Validates the scene (InvalidArgument naming the field), simulates its world, renders its
  // ground texture and every camera's static layer.
  static Result<LiveScene> Create(const Scene& scene);

  const Scene& scene() const { return *scene_; }
  const World& world() const { return *world_; }
  int camera_count() const { return static_cast<int>(renderers_.size()); }
  long frame_count() const { return world_->frame_count(); }
  double fps() const { return scene_->fps; }
  // The camera's index by name; NotFound naming the cameras there are.
  Result<int> CameraIndex(const std::string& name) const;
  const SimCamera& camera(int c) const { return scene_->cameras[static_cast<std::size_t>(c)]; }
  calib::Calibration calibration(int c) const { return CalibrationOf(camera(c)); }

  // Frame `frame` (>= 0; wraps around past the end) of camera `camera`. OutOfRange for a camera
  // or frame out of range. RenderedFrame::frame is the frame number asked for, and its time
  // frame / fps.
  Result<RenderedFrame> Render(int camera, long frame, const RenderOptions& options = {}) const;

  // The people present at frame `frame` (wrapping like Render).
  const std::vector<TargetState>& People(long frame) const;

 private:
  LiveScene() = default;

  // Behind pointers so that a LiveScene moves cheaply and the renderers' scene stays put.
  std::shared_ptr<const Scene> scene_;
  std::shared_ptr<const World> world_;
  std::vector<std::shared_ptr<const CameraRenderer>> renderers_;
};

}  // namespace campos::engine::sim
