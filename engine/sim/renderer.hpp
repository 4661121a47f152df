// Renders one simulated camera with OpenCV alone, and gives the exact ground truth of each frame.
//
// At creation (once per camera), the static layer:
//   - the ground texture warped into the image with the ground plane's homography
//       pixel ~ K [r1 r2 t] A (col, row, 1)^T     A: texture_to_world (ground.hpp), Z = 0
//     inside the texture's rectangle clipped to the half-space in front of the camera (Z_c > 0.05
//     m); the ground's colour beyond it, a haze towards the horizon, and the sky above the horizon
//     (pixels whose ray rises: (R^T K^-1 (u, v, 1))_z >= 0);
//   - the static boxes and tree trunks by casting every pixel's ray against them (slab test),
//     shaded by the sun, with a depth map (camera Z_c of the nearest box surface, +inf elsewhere)
//     that hides people behind them.
// Each frame:
//   - soft cast shadows: every body part's vertices cast along the sun onto Z = 0, their convex
//     hull projected, blurred (sigma = shadow_softness times the caster's height in pixels) and
//     multiplied into the ground (not the boxes, not the sky); the crowns' shadows likewise;
//   - the people and the crowns, far to near (painter's algorithm on camera depth Z_c), each
//     hidden where a box is nearer (depth map), each part's faces culled (back faces) and
//     shaded; people carry a cloth texture that moves with them, the crowns a leafy one; body
//     parts with a vertex behind the camera are not drawn;
//   - the global illumination gain, the lens distortion (the image is rendered through a pinhole
//     camera large enough to hold the distorted view, then remapped: each output pixel takes the
//     pinhole pixel of its undistorted ray, CameraModel::PixelToNormalised), Gaussian sensor
//     noise (a pool drawn once, read at a different offset each frame).
// Ground truth per frame: for each person seen, the bounding box of its projected shape
// (CameraModel::Project of every vertex, lens distortion included) clipped to the image, and its
// visibility: the share of its pixels in the image that no nearer person, box or crown hides
// (from a buffer of who is drawn where); optionally the mask of people's pixels.
//
// Immutable after Create: Render is const, allocates its own buffers, and may be called from
// several threads at once.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "engine/sim/ground.hpp"
#include "engine/sim/scene.hpp"
#include "engine/sim/world.hpp"
#include "engine/status.hpp"

namespace campos::engine::sim {

struct RenderOptions {
  bool mask = false;  // also make RenderedFrame::mask (default: no)

  bool IsValid(std::string* /*error*/) const { return true; }  // every value is valid
};

// One person in one camera's frame.
struct TargetTruth {
  int id = 0;
  cv::Rect2f box_px;      // left, top, width, height; pixel (0, 0)'s centre at (0, 0), the image
                          // spans [-0.5, width - 0.5] x [-0.5, height - 0.5]
  double visibility = 0;  // (0, 1]: share of its pixels in the image that nothing nearer hides
  Eigen::Vector2d foot_px = Eigen::Vector2d::Zero();  // projections of (x, y, 0) and of
  Eigen::Vector2d head_px = Eigen::Vector2d::Zero();  // (x, y, height); maybe outside the image
  double distance_m = 0;  // from the camera centre to the foot point (x, y, 0)
};

struct RenderedFrame {
  long frame = 0;     // 0-based
  double time_s = 0;  // frame / fps
  cv::Mat image;      // BGR, 8 bits a channel, the camera's image size
  cv::Mat mask;       // 8 bits, 255 where a person is seen (not its shadow); empty unless asked
  std::vector<TargetTruth> truth;  // the people seen (visibility > 0), by increasing id
};

class CameraRenderer {
 public:
  // `scene` must be valid and `ground` made from it; camera in [0, cameras.size()).
  static Result<CameraRenderer> Create(const Scene& scene, int camera, const GroundTexture& ground);

  // Frame `frame` of `world` (0 <= frame < world.frame_count()), which must come from the same
  // scene.
  RenderedFrame Render(const World& world, long frame, const RenderOptions& options = {}) const;
  // The same with the people given directly (tests, or a source other than World): looks[i] is
  // how people[i] looks; `frame` sets the time (frame / fps: the crowns' sway, the light) and
  // the noise.
  RenderedFrame RenderPeople(const std::vector<TargetState>& people,
                             const std::vector<TargetLook>& looks, long frame,
                             const RenderOptions& options = {}) const;

  const SimCamera& camera() const { return camera_; }
  // The static layer before lighting changes, noise and distortion (for tests and display).
  const cv::Mat& background() const { return background_; }

 private:
  CameraRenderer() = default;

  struct Drawn;  // one person drawn this frame
  struct Buffers;

  Eigen::Vector2d ToCanvas(const Eigen::Vector3d& camera_point) const;
  // The stages of Create, in order, each filling the members it names: the canvas's size and
  // offset_, and for a distorted camera the remap (LayOutCanvas); the ground texture in
  // background_ (DrawGround); the sky, the haze and takes_shadow_ (DrawSkyAndHaze); the static
  // boxes and trunks in background_ and static_depth_ (DrawStaticBoxes); the noise pool and the
  // texture tiles (MakeNoise).
  void LayOutCanvas();
  void DrawGround(const GroundTexture& ground);
  void DrawSkyAndHaze();
  void DrawStaticBoxes();
  void MakeNoise();
  // `value` (0-255): how dark the caster's shadow is, as a share of shadow_strength.
  void CastShadow(const std::vector<std::vector<Eigen::Vector3d>>& solids, double sigma_px,
                  double value, Buffers* b) const;
  void DrawPerson(const TargetState& state, const TargetLook& look, int index, Buffers* b,
                  std::vector<Drawn>* drawn) const;
  void DrawCrown(const Tree& tree, double time_s, Buffers* b) const;
  // The stages of RenderPeople, in order.
  void DrawShadows(const std::vector<TargetState>& people, const std::vector<TargetLook>& looks,
                   double time_s, Buffers* b) const;
  std::vector<Drawn> DrawObjects(const std::vector<TargetState>& people,
                                 const std::vector<TargetLook>& looks, double time_s,
                                 Buffers* b) const;
  std::vector<TargetTruth> GroundTruth(const std::vector<TargetState>& people,
                                       std::vector<Drawn>* drawn, const Buffers& b) const;
  void Expose(const Buffers& b, long frame, const RenderOptions& options, RenderedFrame* out) const;
  TargetTruth Truth(const TargetState& state) const;

  Scene scene_;
  int index_ = 0;
  SimCamera camera_;
  // The pinhole camera the canvas is rendered with: the camera's K shifted by `offset_`, no
  // distortion, the same pose. Without distortion it is the camera itself.
  calib::CameraModel canvas_model_;
  cv::Point offset_{0, 0};
  bool distorted_ = false;
  cv::Mat background_;    // CV_8UC3, canvas size
  cv::Mat static_depth_;  // CV_32F, camera Z_c of the nearest box surface, +inf elsewhere
  cv::Mat takes_shadow_;  // CV_8U, 255 on the ground (not boxes, not sky)
  cv::Mat in_image_;      // CV_8U, 255 on canvas pixels the output image samples
  cv::Mat map_fixed_, map_fraction_;  // canvas -> image remap (fixed point), when distorted
  cv::Mat map_float_;                 // the same in CV_32FC2, for the nearest-pixel id remap
  cv::Mat noise_plus_, noise_minus_;  // CV_8UC3 pool, |N(0, sigma)| split by sign
  cv::Mat cloth_;                     // CV_16SC3 texture tile laid on people
  cv::Mat leaves_;                    // CV_16SC3 texture tile laid on crowns
};

// Seeded hash of (seed, camera, frame) used for per-frame choices (noise offsets).
std::uint64_t FrameHash(std::uint32_t seed, int camera, long frame);

}  // namespace campos::engine::sim
