// CameraRenderer's set-up: everything about a camera's view that does not move, rendered once
// in Create (the canvas and its remap, the ground, sky and haze, the static boxes, the noise
// pool). The per-frame drawing is in renderer.cpp.

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "engine/sim/raster.hpp"
#include "engine/sim/renderer.hpp"
#include "engine/sim/shapes.hpp"

namespace campos::engine::sim {
namespace {

using raster::Bounds;
using raster::ClipNear;
using raster::FillConvex;
using raster::kNearM;
using raster::kNoisePad;
using raster::kTile;

constexpr float kFar = std::numeric_limits<float>::infinity();

// A tile of signed texture values: fine noise of `sigma_fine` and blobs of `sigma_blob` about
// `blob` pixels wide, wrapping at its edges (read modulo kTile).
cv::Mat TextureTile(cv::RNG& rng, double sigma_fine, double sigma_blob, int blob) {
  cv::Mat fine(kTile, kTile, CV_32FC3);
  rng.fill(fine, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(sigma_fine));
  cv::Mat small(kTile / blob, kTile / blob, CV_32FC1);
  rng.fill(small, cv::RNG::NORMAL, 0, sigma_blob);
  cv::Mat blobs;
  cv::resize(small, blobs, cv::Size(kTile, kTile), 0, 0, cv::INTER_CUBIC);
  cv::Mat blobs3;
  cv::merge(std::vector<cv::Mat>{blobs, blobs, blobs}, blobs3);
  cv::Mat sum = fine + blobs3;
  cv::Mat out;
  sum.convertTo(out, CV_16SC3);
  return out;
}

}  // namespace

Result<CameraRenderer> CameraRenderer::Create(const Scene& scene, int camera,
                                              const GroundTexture& ground) {
  std::string error;
  if (!scene.IsValid(&error)) return InvalidArgument(error);
  if (camera < 0 || camera >= static_cast<int>(scene.cameras.size())) {
    return InvalidArgument("camera " + std::to_string(camera) + " is not in the scene");
  }
  if (ground.image.empty() || ground.image.type() != CV_8UC3) {
    return InvalidArgument("the ground texture must be a BGR image");
  }
  CameraRenderer r;
  r.scene_ = scene;
  r.index_ = camera;
  r.camera_ = scene.cameras[static_cast<std::size_t>(camera)];
  r.distorted_ = r.camera_.model.distortion.model != calib::DistortionModel::kNone;
  r.canvas_model_ = r.camera_.model;
  r.canvas_model_.distortion = calib::Distortion{};
  r.LayOutCanvas();
  r.DrawGround(ground);
  r.DrawSkyAndHaze();
  r.DrawStaticBoxes();
  r.MakeNoise();
  return r;
}

void CameraRenderer::LayOutCanvas() {
  const calib::CameraModel& model = camera_.model;
  const cv::Size image_size = model.image_size;
  // --- the canvas: the pinhole view that holds every ray of the (distorted) image ------------
  cv::Size canvas_size = image_size;
  if (distorted_) {
    const calib::Intrinsics& k = model.intrinsics;
    auto pinhole = [&](const Eigen::Vector2d& n) {
      return Eigen::Vector2d(k.fx * n.x() + k.skew * n.y() + k.cx, k.fy * n.y() + k.cy);
    };
    double u0 = 0, v0 = 0, u1 = image_size.width - 1, v1 = image_size.height - 1;
    auto include = [&](double u, double v) {
      auto n = model.PixelToNormalised({u, v});
      if (!n.ok()) return;
      const Eigen::Vector2d q = pinhole(*n);
      u0 = std::min(u0, q.x());
      v0 = std::min(v0, q.y());
      u1 = std::max(u1, q.x());
      v1 = std::max(v1, q.y());
    };
    for (int u = 0; u < image_size.width; u += 2) {
      include(u, 0);
      include(u, image_size.height - 1);
    }
    for (int v = 0; v < image_size.height; v += 2) {
      include(0, v);
      include(image_size.width - 1, v);
    }
    include(image_size.width - 1, image_size.height - 1);
    // At most three image sizes across: beyond, a strong lens maps too few pixels to matter.
    u0 = std::max(u0, -1.0 * image_size.width);
    v0 = std::max(v0, -1.0 * image_size.height);
    u1 = std::min(u1, 2.0 * image_size.width);
    v1 = std::min(v1, 2.0 * image_size.height);
    offset_ = {2 - static_cast<int>(std::floor(u0)), 2 - static_cast<int>(std::floor(v0))};
    canvas_size = {static_cast<int>(std::ceil(u1)) + offset_.x + 3,
                   static_cast<int>(std::ceil(v1)) + offset_.y + 3};
    canvas_model_.intrinsics.cx += offset_.x;
    canvas_model_.intrinsics.cy += offset_.y;
    canvas_model_.image_size = canvas_size;
    map_float_.create(image_size, CV_32FC2);
    in_image_ = cv::Mat::zeros(canvas_size, CV_8U);
    for (int v = 0; v < image_size.height; ++v) {
      cv::Vec2f* m = map_float_.ptr<cv::Vec2f>(v);
      for (int u = 0; u < image_size.width; ++u) {
        auto n = model.PixelToNormalised({static_cast<double>(u), static_cast<double>(v)});
        if (!n.ok()) {
          m[u] = {-1, -1};
          continue;
        }
        const Eigen::Vector2d q = pinhole(*n) + Eigen::Vector2d(offset_.x, offset_.y);
        m[u] = {static_cast<float>(q.x()), static_cast<float>(q.y())};
        const int qx = static_cast<int>(std::floor(q.x()));
        const int qy = static_cast<int>(std::floor(q.y()));
        for (int dy = 0; dy <= 1; ++dy) {
          for (int dx = 0; dx <= 1; ++dx) {
            const int x = qx + dx;
            const int y = qy + dy;
            if (x >= 0 && y >= 0 && x < canvas_size.width && y < canvas_size.height) {
              in_image_.at<uchar>(y, x) = 255;
            }
          }
        }
      }
    }
    cv::convertMaps(map_float_, cv::noArray(), map_fixed_, map_fraction_, CV_16SC2);
  } else {
    in_image_ = cv::Mat(canvas_size, CV_8U, cv::Scalar(255));
  }
}

void CameraRenderer::DrawGround(const GroundTexture& ground) {
  const calib::CameraModel& model = camera_.model;
  const cv::Size canvas_size = canvas_model_.image_size;
  // --- the ground: the texture through the homography of Z = 0 -------------------------------
  const Eigen::Matrix3d k = canvas_model_.K();
  const Eigen::Matrix3d& rot = model.rotation;
  const Eigen::Vector3d& tr = model.translation;
  Eigen::Matrix3d plane;  // camera_from_ground for points (X, Y, 1) of Z = 0
  plane.col(0) = rot.col(0);
  plane.col(1) = rot.col(1);
  plane.col(2) = tr;
  const Eigen::Matrix3d h = k * plane * ground.TextureToWorld();
  cv::Mat hm(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) hm.at<double>(i, j) = h(i, j);
  }
  cv::Mat floor_image;
  cv::warpPerspective(ground.image, floor_image, hm, canvas_size, cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, ground.beyond_bgr);
  // The texture's rectangle, clipped to the half-space in front of the camera: outside it the
  // warp is not the ground (behind the camera the homography mirrors the plane).
  const double half = 0.5 / ground.texels_per_m;
  const Eigen::Vector2d lo = ground.origin_m - Eigen::Vector2d(half, half);
  const Eigen::Vector2d hi =
      lo + Eigen::Vector2d(ground.image.cols, ground.image.rows) / ground.texels_per_m;
  std::vector<Eigen::Vector3d> rect = {
      {lo.x(), lo.y(), 0}, {hi.x(), lo.y(), 0}, {hi.x(), hi.y(), 0}, {lo.x(), hi.y(), 0}};
  for (Eigen::Vector3d& p : rect) p = rot * p + tr;
  std::vector<Eigen::Vector2d> polygon;
  for (const Eigen::Vector3d& p : ClipNear(rect, kNearM)) polygon.push_back(ToCanvas(p));
  cv::Mat on_texture = cv::Mat::zeros(canvas_size, CV_8U);
  FillConvex(on_texture, polygon, {0, 0}, cv::Scalar(255));
  background_.create(canvas_size, CV_8UC3);
  floor_image.copyTo(background_, on_texture);
  background_.setTo(ground.beyond_bgr, ~on_texture);
}

void CameraRenderer::DrawSkyAndHaze() {
  const calib::CameraModel& model = camera_.model;
  const cv::Size canvas_size = canvas_model_.image_size;
  const Eigen::Matrix3d k = canvas_model_.K();
  const Eigen::Matrix3d& rot = model.rotation;
  // --- sky and haze, per pixel from its ray ---------------------------------------------------
  const Eigen::Matrix3d ray_from_pixel = rot.transpose() * k.inverse();  // d = R^T K^-1 (u, v, 1)
  const Eigen::Vector3d centre = model.Centre();
  const cv::Vec3d horizon(222, 212, 200);
  const cv::Vec3d zenith(200, 150, 95);
  takes_shadow_ = cv::Mat::zeros(canvas_size, CV_8U);
  for (int v = 0; v < canvas_size.height; ++v) {
    cv::Vec3b* px = background_.ptr<cv::Vec3b>(v);
    uchar* ground_px = takes_shadow_.ptr<uchar>(v);
    for (int u = 0; u < canvas_size.width; ++u) {
      const Eigen::Vector3d d = ray_from_pixel * Eigen::Vector3d(u, v, 1);
      const double dz = d.z() / d.norm();
      if (dz > -1e-3) {
        const double w = std::min(1.0, std::asin(std::max(0.0, dz)) / 0.6);
        const cv::Vec3d c = horizon * (1 - w) + zenith * w;
        px[u] = cv::Vec3b(cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]),
                          cv::saturate_cast<uchar>(c[2]));
        continue;
      }
      ground_px[u] = 255;
      const double distance = (-centre.z() / d.z()) * d.norm();
      const double haze = 1 - std::exp(-distance / 180.0);
      if (haze > 0.004) {
        for (int c = 0; c < 3; ++c) {
          px[u][c] = cv::saturate_cast<uchar>(px[u][c] * (1 - haze) + horizon[c] * haze);
        }
      }
    }
  }
}

void CameraRenderer::DrawStaticBoxes() {
  const calib::CameraModel& model = camera_.model;
  const cv::Size canvas_size = canvas_model_.image_size;
  const Eigen::Matrix3d& rot = model.rotation;
  const Eigen::Vector3d& tr = model.translation;
  const Eigen::Vector3d centre = model.Centre();
  // d = R^T K^-1 (u, v, 1)
  const Eigen::Matrix3d ray_from_pixel = rot.transpose() * canvas_model_.K().inverse();
  const Scene& scene = scene_;
  // --- static boxes and trunks, ray cast --------------------------------------------------------
  static_depth_ = cv::Mat(canvas_size, CV_32F, cv::Scalar(kFar));
  std::vector<StaticBox> boxes = scene.boxes;
  for (const Tree& t : scene.trees) boxes.push_back(TrunkBox(t));
  for (std::size_t bi = 0; bi < boxes.size(); ++bi) {
    const StaticBox& b = boxes[bi];
    const auto corners = BoxCorners(b);
    std::vector<Eigen::Vector2d> projected;
    bool all_in_front = true;
    for (const Eigen::Vector3d& c : corners) {
      const Eigen::Vector3d pc = rot * c + tr;
      if (pc.z() <= kNearM) {
        all_in_front = false;
        break;
      }
      projected.push_back(ToCanvas(pc));
    }
    cv::Rect area(0, 0, canvas_size.width, canvas_size.height);
    if (all_in_front) area &= Bounds(projected, 1);
    if (area.empty()) continue;
    const double yaw = b.yaw_deg * M_PI / 180.0;
    Eigen::Matrix3d axes;  // rows: the box's axes in the world frame
    axes << std::cos(yaw), std::sin(yaw), 0, -std::sin(yaw), std::cos(yaw), 0, 0, 0, 1;
    const Eigen::Vector3d half_size(0.5 * b.length_m, 0.5 * b.width_m, 0.5 * b.height_m);
    const Eigen::Vector3d box_centre(b.centre_m.x(), b.centre_m.y(), 0.5 * b.height_m);
    const Eigen::Vector3d o = axes * (centre - box_centre);
    const std::uint32_t box_seed = scene.seed * 7919U + static_cast<std::uint32_t>(bi) * 104729U;
    for (int v = area.y; v < area.y + area.height; ++v) {
      float* depth = static_depth_.ptr<float>(v);
      cv::Vec3b* px = background_.ptr<cv::Vec3b>(v);
      uchar* ground_px = takes_shadow_.ptr<uchar>(v);
      for (int u = area.x; u < area.x + area.width; ++u) {
        // d has camera Z_c = 1 per unit of s, so the hit's depth Z_c is its s.
        const Eigen::Vector3d d = ray_from_pixel * Eigen::Vector3d(u, v, 1);
        const Eigen::Vector3d dl = axes * d;
        double t_in = -1e300, t_out = 1e300;
        int axis = -1;
        double sign = 1;
        bool miss = false;
        for (int a = 0; a < 3 && !miss; ++a) {
          if (std::abs(dl[a]) < 1e-12) {
            if (std::abs(o[a]) > half_size[a]) miss = true;
            continue;
          }
          double t1 = (-half_size[a] - o[a]) / dl[a];
          double t2 = (half_size[a] - o[a]) / dl[a];
          if (t1 > t2) std::swap(t1, t2);
          if (t1 > t_in) {
            t_in = t1;
            axis = a;
            sign = dl[a] > 0 ? -1 : 1;
          }
          t_out = std::min(t_out, t2);
        }
        if (miss || axis < 0 || t_in > t_out || t_in <= kNearM || t_in >= depth[u]) continue;
        const Eigen::Vector3d normal = axes.row(axis).transpose() * sign;
        const Eigen::Vector3d hit_local = o + dl * t_in;
        const int a1 = (axis + 1) % 3;
        const int a2 = (axis + 2) % 3;
        const double texture =
            0.9 + 0.14 * ValueNoise(hit_local[a1] * 3, hit_local[a2] * 3, box_seed) +
            0.08 * ValueNoise(hit_local[a1] * 25, hit_local[a2] * 25, box_seed + 1);
        const double shade = Brightness(scene.lighting, normal) * texture;
        depth[u] = static_cast<float>(t_in);
        px[u] = cv::Vec3b(cv::saturate_cast<uchar>(b.colour_bgr[0] * shade),
                          cv::saturate_cast<uchar>(b.colour_bgr[1] * shade),
                          cv::saturate_cast<uchar>(b.colour_bgr[2] * shade));
        ground_px[u] = 0;
      }
    }
  }
}

void CameraRenderer::MakeNoise() {
  const cv::Size image_size = camera_.model.image_size;
  const Scene& scene = scene_;
  const int camera = index_;
  // --- the noise pool and the texture tiles ------------------------------------------------------
  cv::RNG rng(FrameHash(scene.seed, camera, -1));
  const cv::Size pool(image_size.width + kNoisePad, image_size.height + kNoisePad);
  cv::Mat noise(pool, CV_32FC3);
  rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(scene.sensor.noise_sigma));
  cv::Mat plus = cv::max(noise, 0.0);
  cv::Mat minus = cv::max(-noise, 0.0);
  plus.convertTo(noise_plus_, CV_8UC3);  // rounds to nearest
  minus.convertTo(noise_minus_, CV_8UC3);
  cloth_ = TextureTile(rng, 5, 5, 8);
  leaves_ = TextureTile(rng, 16, 22, 4);
}

}  // namespace campos::engine::sim
