#include "engine/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "engine/sim/shapes.hpp"

namespace campos::engine::sim {
namespace {

constexpr double kNearM = 0.05;  // camera Z_c below which nothing is drawn
constexpr int kNoisePad = 32;    // the noise pool is this much larger than the image each way
constexpr int kTile = 64;        // side of the texture tiles, pixels
constexpr float kFar = std::numeric_limits<float>::infinity();

// Sutherland-Hodgman: the part of a planar polygon (camera frame) with Z_c >= near.
std::vector<Eigen::Vector3d> ClipNear(const std::vector<Eigen::Vector3d>& polygon, double near) {
  std::vector<Eigen::Vector3d> out;
  const std::size_t n = polygon.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& a = polygon[i];
    const Eigen::Vector3d& b = polygon[(i + 1) % n];
    const bool a_in = a.z() >= near;
    const bool b_in = b.z() >= near;
    if (a_in) out.push_back(a);
    if (a_in != b_in) out.push_back(a + (b - a) * ((near - a.z()) / (b.z() - a.z())));
  }
  return out;
}

// Fixed-point vertices (4 fractional bits) for cv::fillConvexPoly, relative to `origin`, clamped
// far outside any image so that the integers cannot overflow.
std::vector<cv::Point> Fixed(const std::vector<Eigen::Vector2d>& points, cv::Point origin) {
  std::vector<cv::Point> out;
  out.reserve(points.size());
  for (const Eigen::Vector2d& p : points) {
    const double x = std::clamp((p.x() - origin.x) * 16, -1e8, 1e8);
    const double y = std::clamp((p.y() - origin.y) * 16, -1e8, 1e8);
    out.emplace_back(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
  }
  return out;
}

void FillConvex(cv::Mat& image, const std::vector<Eigen::Vector2d>& points, cv::Point origin,
                const cv::Scalar& colour) {
  if (points.size() < 3) return;
  cv::fillConvexPoly(image, Fixed(points, origin), colour, cv::LINE_8, 4);
}

std::vector<Eigen::Vector2d> Hull(const std::vector<Eigen::Vector2d>& points) {
  std::vector<cv::Point2f> in;
  in.reserve(points.size());
  for (const Eigen::Vector2d& p : points) {
    in.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  std::vector<cv::Point2f> hull;
  if (in.size() >= 3) cv::convexHull(in, hull);
  std::vector<Eigen::Vector2d> out;
  for (const cv::Point2f& p : hull) out.emplace_back(p.x, p.y);
  return out;
}

cv::Rect Bounds(const std::vector<Eigen::Vector2d>& points, int margin) {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const Eigen::Vector2d& p : points) {
    x0 = std::min(x0, p.x());
    y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x());
    y1 = std::max(y1, p.y());
  }
  if (points.empty()) return {};
  x0 = std::clamp(x0, -1e7, 1e7);
  y0 = std::clamp(y0, -1e7, 1e7);
  x1 = std::clamp(x1, -1e7, 1e7);
  y1 = std::clamp(y1, -1e7, 1e7);
  const int l = static_cast<int>(std::floor(x0)) - margin;
  const int t = static_cast<int>(std::floor(y0)) - margin;
  const int r = static_cast<int>(std::ceil(x1)) + margin;
  const int b = static_cast<int>(std::ceil(y1)) + margin;
  return {l, t, r - l + 1, b - t + 1};
}

cv::Scalar Shade(const cv::Scalar& colour, double brightness) {
  return {colour[0] * brightness, colour[1] * brightness, colour[2] * brightness};
}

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

std::uint64_t FrameHash(std::uint32_t seed, int camera, long frame) {
  std::uint64_t x = static_cast<std::uint64_t>(seed) * 0x9E3779B97F4A7C15ULL +
                    static_cast<std::uint64_t>(camera + 1) * 0xBF58476D1CE4E5B9ULL +
                    static_cast<std::uint64_t>(frame + 7) * 0x94D049BB133111EBULL;
  x ^= x >> 30;
  x *= 0xBF58476D1CE4E5B9ULL;
  x ^= x >> 27;
  x *= 0x94D049BB133111EBULL;
  x ^= x >> 31;
  return x;
}

struct CameraRenderer::Buffers {
  cv::Mat canvas;       // CV_8UC3
  cv::Mat ids;          // CV_16U: 1 + the index (in the frame's list) of the person seen there
  cv::Mat shadow;       // CV_8U: cast shadow, 255 full
  cv::Rect shadow_roi;  // where `shadow` was written
};

struct CameraRenderer::Drawn {
  int index = 0;
  cv::Rect roi;
  long pixels = 0;                        // its pixels in the image, hidden or not
  std::vector<Eigen::Vector3d> vertices;  // world frame, of the parts drawn
};

Eigen::Vector2d CameraRenderer::ToCanvas(const Eigen::Vector3d& pc) const {
  const calib::Intrinsics& k = canvas_model_.intrinsics;
  const double x = pc.x() / pc.z();
  const double y = pc.y() / pc.z();
  return {k.fx * x + k.skew * y + k.cx, k.fy * y + k.cy};
}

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
  const calib::CameraModel& model = r.camera_.model;
  const cv::Size image_size = model.image_size;
  r.distorted_ = model.distortion.model != calib::DistortionModel::kNone;
  r.canvas_model_ = model;
  r.canvas_model_.distortion = calib::Distortion{};

  // --- the canvas: the pinhole view that holds every ray of the (distorted) image ------------
  cv::Size canvas_size = image_size;
  if (r.distorted_) {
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
    r.offset_ = {2 - static_cast<int>(std::floor(u0)), 2 - static_cast<int>(std::floor(v0))};
    canvas_size = {static_cast<int>(std::ceil(u1)) + r.offset_.x + 3,
                   static_cast<int>(std::ceil(v1)) + r.offset_.y + 3};
    r.canvas_model_.intrinsics.cx += r.offset_.x;
    r.canvas_model_.intrinsics.cy += r.offset_.y;
    r.canvas_model_.image_size = canvas_size;
    r.map_float_.create(image_size, CV_32FC2);
    r.in_image_ = cv::Mat::zeros(canvas_size, CV_8U);
    for (int v = 0; v < image_size.height; ++v) {
      cv::Vec2f* m = r.map_float_.ptr<cv::Vec2f>(v);
      for (int u = 0; u < image_size.width; ++u) {
        auto n = model.PixelToNormalised({static_cast<double>(u), static_cast<double>(v)});
        if (!n.ok()) {
          m[u] = {-1, -1};
          continue;
        }
        const Eigen::Vector2d q = pinhole(*n) + Eigen::Vector2d(r.offset_.x, r.offset_.y);
        m[u] = {static_cast<float>(q.x()), static_cast<float>(q.y())};
        const int qx = static_cast<int>(std::floor(q.x()));
        const int qy = static_cast<int>(std::floor(q.y()));
        for (int dy = 0; dy <= 1; ++dy) {
          for (int dx = 0; dx <= 1; ++dx) {
            const int x = qx + dx;
            const int y = qy + dy;
            if (x >= 0 && y >= 0 && x < canvas_size.width && y < canvas_size.height) {
              r.in_image_.at<uchar>(y, x) = 255;
            }
          }
        }
      }
    }
    cv::convertMaps(r.map_float_, cv::noArray(), r.map_fixed_, r.map_fraction_, CV_16SC2);
  } else {
    r.in_image_ = cv::Mat(canvas_size, CV_8U, cv::Scalar(255));
  }

  // --- the ground: the texture through the homography of Z = 0 -------------------------------
  const Eigen::Matrix3d k = r.canvas_model_.K();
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
  for (const Eigen::Vector3d& p : ClipNear(rect, kNearM)) polygon.push_back(r.ToCanvas(p));
  cv::Mat on_texture = cv::Mat::zeros(canvas_size, CV_8U);
  FillConvex(on_texture, polygon, {0, 0}, cv::Scalar(255));
  r.background_.create(canvas_size, CV_8UC3);
  floor_image.copyTo(r.background_, on_texture);
  r.background_.setTo(ground.beyond_bgr, ~on_texture);

  // --- sky and haze, per pixel from its ray ---------------------------------------------------
  const Eigen::Matrix3d ray_from_pixel = rot.transpose() * k.inverse();  // d = R^T K^-1 (u, v, 1)
  const Eigen::Vector3d centre = model.Centre();
  const cv::Vec3d horizon(222, 212, 200);
  const cv::Vec3d zenith(200, 150, 95);
  r.takes_shadow_ = cv::Mat::zeros(canvas_size, CV_8U);
  for (int v = 0; v < canvas_size.height; ++v) {
    cv::Vec3b* px = r.background_.ptr<cv::Vec3b>(v);
    uchar* ground_px = r.takes_shadow_.ptr<uchar>(v);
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

  // --- static boxes and trunks, ray cast --------------------------------------------------------
  r.static_depth_ = cv::Mat(canvas_size, CV_32F, cv::Scalar(kFar));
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
      projected.push_back(r.ToCanvas(pc));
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
      float* depth = r.static_depth_.ptr<float>(v);
      cv::Vec3b* px = r.background_.ptr<cv::Vec3b>(v);
      uchar* ground_px = r.takes_shadow_.ptr<uchar>(v);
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

  // --- the noise pool and the texture tiles ------------------------------------------------------
  cv::RNG rng(FrameHash(scene.seed, camera, -1));
  const cv::Size pool(image_size.width + kNoisePad, image_size.height + kNoisePad);
  cv::Mat noise(pool, CV_32FC3);
  rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(scene.sensor.noise_sigma));
  cv::Mat plus = cv::max(noise, 0.0);
  cv::Mat minus = cv::max(-noise, 0.0);
  plus.convertTo(r.noise_plus_, CV_8UC3);  // rounds to nearest
  minus.convertTo(r.noise_minus_, CV_8UC3);
  r.cloth_ = TextureTile(rng, 5, 5, 8);
  r.leaves_ = TextureTile(rng, 16, 22, 4);
  return r;
}

void CameraRenderer::CastShadow(const std::vector<std::vector<Eigen::Vector3d>>& solids,
                                double sigma_px, double value, Buffers* b) const {
  const Eigen::Vector3d sun = scene_.lighting.SunDirection();
  const Eigen::Matrix3d& rot = camera_.model.rotation;
  const Eigen::Vector3d& tr = camera_.model.translation;
  std::vector<std::vector<Eigen::Vector2d>> polygons;
  std::vector<Eigen::Vector2d> all;
  for (const std::vector<Eigen::Vector3d>& solid : solids) {
    std::vector<Eigen::Vector2d> ground;
    ground.reserve(solid.size());
    for (const Eigen::Vector3d& p : solid) ground.push_back(ShadowOnGround(p, sun));
    std::vector<Eigen::Vector3d> camera_polygon;
    for (const Eigen::Vector2d& g : Hull(ground)) {
      camera_polygon.push_back(rot * Eigen::Vector3d(g.x(), g.y(), 0) + tr);
    }
    std::vector<Eigen::Vector2d> image_polygon;
    for (const Eigen::Vector3d& p : ClipNear(camera_polygon, kNearM)) {
      image_polygon.push_back(ToCanvas(p));
    }
    if (image_polygon.size() < 3) continue;
    all.insert(all.end(), image_polygon.begin(), image_polygon.end());
    polygons.push_back(std::move(image_polygon));
  }
  if (polygons.empty()) return;
  const int margin = static_cast<int>(std::ceil(3 * sigma_px)) + 1;
  const cv::Rect roi = Bounds(all, margin) & cv::Rect(0, 0, b->canvas.cols, b->canvas.rows);
  if (roi.empty()) return;
  cv::Mat local = cv::Mat::zeros(roi.size(), CV_8U);
  for (const auto& polygon : polygons) {
    FillConvex(local, polygon, roi.tl(), cv::Scalar(value));
  }
  if (sigma_px >= 0.3) cv::GaussianBlur(local, local, cv::Size(), sigma_px);
  cv::Mat target = b->shadow(roi);
  cv::max(target, local, target);
  b->shadow_roi = b->shadow_roi.empty() ? roi : (b->shadow_roi | roi);
}

void CameraRenderer::DrawPerson(const TargetState& state, const TargetLook& look, int index,
                                Buffers* b, std::vector<Drawn>* drawn) const {
  const Eigen::Matrix3d& rot = camera_.model.rotation;
  const Eigen::Vector3d& tr = camera_.model.translation;
  const Eigen::Vector3d centre = camera_.model.Centre();
  const double depth =
      (rot * Eigen::Vector3d(state.position_m.x(), state.position_m.y(), 0.5 * state.height_m) + tr)
          .z();
  if (depth <= kNearM) return;
  std::vector<Part> parts = PersonParts(state, look);
  struct Kept {
    const Part* part;
    double distance;
  };
  std::vector<Kept> kept;
  std::vector<Eigen::Vector2d> all;
  Drawn d;
  d.index = index;
  for (const Part& p : parts) {
    bool in_front = true;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto* ring : {&p.bottom, &p.top}) {
      for (const Eigen::Vector3d& v : *ring) {
        if ((rot * v + tr).z() <= kNearM) in_front = false;
        mean += v;
      }
    }
    if (!in_front) continue;
    mean /= static_cast<double>(p.bottom.size() + p.top.size());
    kept.push_back({&p, (mean - centre).norm()});
    for (const auto* ring : {&p.bottom, &p.top}) {
      for (const Eigen::Vector3d& v : *ring) {
        all.push_back(ToCanvas(rot * v + tr));
        d.vertices.push_back(v);
      }
    }
  }
  if (kept.empty()) return;
  const cv::Rect roi = Bounds(all, 2) & cv::Rect(0, 0, b->canvas.cols, b->canvas.rows);
  if (roi.empty()) return;
  std::sort(kept.begin(), kept.end(),
            [](const Kept& x, const Kept& y) { return x.distance > y.distance; });
  cv::Mat patch(roi.size(), CV_8UC3, cv::Scalar::all(0));
  cv::Mat silhouette = cv::Mat::zeros(roi.size(), CV_8U);
  const double ambient = scene_.lighting.ambient;
  for (const Kept& k : kept) {
    const Part& p = *k.part;
    const std::size_t n = p.bottom.size();
    std::vector<Eigen::Vector2d> bottom_px(n), top_px(n);
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < n; ++j) {
      bottom_px[j] = ToCanvas(rot * p.bottom[j] + tr);
      top_px[j] = ToCanvas(rot * p.top[j] + tr);
      axis += p.bottom[j] + p.top[j];
    }
    axis /= static_cast<double>(2 * n);
    std::vector<Eigen::Vector2d> outline = bottom_px;
    outline.insert(outline.end(), top_px.begin(), top_px.end());
    const std::vector<Eigen::Vector2d> hull = Hull(outline);
    FillConvex(silhouette, hull, roi.tl(), cv::Scalar(255));
    // The hull first, in the shade, so that no seam between faces stays unpainted.
    FillConvex(patch, hull, roi.tl(), Shade(p.colour_bgr, ambient));
    for (std::size_t j = 0; j < n; ++j) {
      const std::size_t j1 = (j + 1) % n;
      const Eigen::Vector3d face_centre =
          0.25 * (p.bottom[j] + p.bottom[j1] + p.top[j] + p.top[j1]);
      Eigen::Vector3d normal = (p.bottom[j1] - p.bottom[j]).cross(p.top[j] - p.bottom[j]);
      if (normal.squaredNorm() < 1e-18) continue;
      normal.normalize();
      if (normal.dot(face_centre - axis) < 0) normal = -normal;
      if (normal.dot(centre - face_centre) <= 0) continue;  // faces away from the camera
      FillConvex(patch, {bottom_px[j], bottom_px[j1], top_px[j1], top_px[j]}, roi.tl(),
                 Shade(p.colour_bgr, Brightness(scene_.lighting, normal)));
    }
    if (centre.z() > p.top[0].z()) {
      FillConvex(patch, top_px, roi.tl(),
                 Shade(p.colour_bgr, Brightness(scene_.lighting, Eigen::Vector3d::UnitZ())));
    }
  }
  // Into the canvas where no box is nearer, with the cloth texture anchored to the body.
  const int tx = (state.id * 17) % kTile;
  const int ty = (state.id * 29) % kTile;
  const std::uint16_t id_value = static_cast<std::uint16_t>(index + 1);
  for (int y = 0; y < roi.height; ++y) {
    const uchar* sil = silhouette.ptr<uchar>(y);
    const cv::Vec3b* src = patch.ptr<cv::Vec3b>(y);
    const cv::Vec3s* tex = cloth_.ptr<cv::Vec3s>((y + ty) % kTile);
    const float* depth_row = static_depth_.ptr<float>(roi.y + y);
    const uchar* inside = in_image_.ptr<uchar>(roi.y + y);
    cv::Vec3b* dst = b->canvas.ptr<cv::Vec3b>(roi.y + y);
    std::uint16_t* ids = b->ids.ptr<std::uint16_t>(roi.y + y);
    for (int x = 0; x < roi.width; ++x) {
      if (sil[x] == 0) continue;
      const int cx = roi.x + x;
      if (inside[cx] != 0) ++d.pixels;
      if (!(depth_row[cx] > depth)) continue;
      const cv::Vec3s& t = tex[(x + tx) % kTile];
      dst[cx] = cv::Vec3b(cv::saturate_cast<uchar>(src[x][0] + t[0]),
                          cv::saturate_cast<uchar>(src[x][1] + t[1]),
                          cv::saturate_cast<uchar>(src[x][2] + t[2]));
      ids[cx] = id_value;
    }
  }
  d.roi = roi;
  drawn->push_back(std::move(d));
}

void CameraRenderer::DrawCrown(const Tree& tree, double time_s, Buffers* b) const {
  const Eigen::Matrix3d& rot = camera_.model.rotation;
  const Eigen::Vector3d& tr = camera_.model.translation;
  std::vector<Eigen::Vector3d> normals;
  const std::vector<Eigen::Vector3d> points = CrownPoints(tree, time_s, &normals);
  std::vector<Eigen::Vector2d> all, lit;
  const Eigen::Vector3d sun = scene_.lighting.SunDirection();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d pc = rot * points[i] + tr;
    if (pc.z() <= kNearM) return;
    all.push_back(ToCanvas(pc));
    if (normals[i].dot(sun) > 0.15) lit.push_back(all.back());
  }
  const double depth = (rot * CrownCentre(tree, time_s) + tr).z() - tree.crown_radius_m;
  const cv::Rect roi = Bounds(all, 1) & cv::Rect(0, 0, b->canvas.cols, b->canvas.rows);
  if (roi.empty()) return;
  cv::Mat patch(roi.size(), CV_8UC3, cv::Scalar::all(0));
  cv::Mat silhouette = cv::Mat::zeros(roi.size(), CV_8U);
  const std::vector<Eigen::Vector2d> hull = Hull(all);
  FillConvex(silhouette, hull, roi.tl(), cv::Scalar(255));
  FillConvex(patch, hull, roi.tl(), Shade(tree.crown_colour_bgr, scene_.lighting.ambient));
  const double lit_brightness = scene_.lighting.ambient + (1 - scene_.lighting.ambient) * 0.75;
  FillConvex(patch, Hull(lit), roi.tl(), Shade(tree.crown_colour_bgr, lit_brightness));
  // The leaves move with the crown: their texture is anchored to its projected centre.
  const Eigen::Vector2d c = ToCanvas(rot * CrownCentre(tree, time_s) + tr);
  const int ax = static_cast<int>(std::lround(c.x())) - roi.x;
  const int ay = static_cast<int>(std::lround(c.y())) - roi.y;
  auto wrap = [](int v) { return ((v % kTile) + kTile) % kTile; };
  for (int y = 0; y < roi.height; ++y) {
    const uchar* sil = silhouette.ptr<uchar>(y);
    const cv::Vec3b* src = patch.ptr<cv::Vec3b>(y);
    const cv::Vec3s* tex = leaves_.ptr<cv::Vec3s>(wrap(y - ay));
    const float* depth_row = static_depth_.ptr<float>(roi.y + y);
    cv::Vec3b* dst = b->canvas.ptr<cv::Vec3b>(roi.y + y);
    std::uint16_t* ids = b->ids.ptr<std::uint16_t>(roi.y + y);
    for (int x = 0; x < roi.width; ++x) {
      const int cx = roi.x + x;
      if (sil[x] == 0 || !(depth_row[cx] > depth)) continue;
      const cv::Vec3s& t = tex[wrap(x - ax)];
      dst[cx] = cv::Vec3b(cv::saturate_cast<uchar>(src[x][0] + t[0]),
                          cv::saturate_cast<uchar>(src[x][1] + 1.2 * t[1]),
                          cv::saturate_cast<uchar>(src[x][2] + t[2]));
      ids[cx] = 0;  // foliage hides whoever is behind it
    }
  }
}

TargetTruth CameraRenderer::Truth(const TargetState& state) const {
  const calib::CameraModel& m = camera_.model;
  TargetTruth t;
  t.id = state.id;
  const Eigen::Vector3d foot(state.position_m.x(), state.position_m.y(), 0);
  const Eigen::Vector3d head(state.position_m.x(), state.position_m.y(), state.height_m);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto project = [&](const Eigen::Vector3d& p) {
    auto q = m.Project(p);
    return q.ok() ? q.value() : Eigen::Vector2d(nan, nan);
  };
  t.foot_px = project(foot);
  t.head_px = project(head);
  t.distance_m = (foot - m.Centre()).norm();
  return t;
}

RenderedFrame CameraRenderer::Render(const World& world, long frame,
                                     const RenderOptions& options) const {
  const std::vector<TargetState>& people = world.Frame(frame);
  std::vector<TargetLook> looks;
  looks.reserve(people.size());
  for (const TargetState& s : people) looks.push_back(world.Look(s.id));
  return RenderPeople(people, looks, frame, options);
}

RenderedFrame CameraRenderer::RenderPeople(const std::vector<TargetState>& people,
                                           const std::vector<TargetLook>& looks, long frame,
                                           const RenderOptions& options) const {
  RenderedFrame out;
  out.frame = frame;
  out.time_s = static_cast<double>(frame) / scene_.fps;
  const double t = out.time_s;
  Buffers b;
  b.canvas = background_.clone();
  b.ids = cv::Mat::zeros(background_.size(), CV_16U);
  b.shadow = cv::Mat::zeros(background_.size(), CV_8U);
  const calib::CameraModel& m = camera_.model;
  const Eigen::Matrix3d& rot = m.rotation;
  const Eigen::Vector3d& tr = m.translation;
  const Lighting& light = scene_.lighting;
  // looks[i] for people[i]; a missing one (a caller's bug) draws as the default look.
  static const TargetLook kDefaultLook{};
  auto look_of = [&](std::size_t i) -> const TargetLook& {
    return i < looks.size() ? looks[i] : kDefaultLook;
  };

  // Shadows first: they fall on the ground, under everything else.
  if (light.shadow_strength > 0) {
    for (std::size_t i = 0; i < people.size(); ++i) {
      const TargetState& s = people[i];
      std::vector<std::vector<Eigen::Vector3d>> solids;
      for (const Part& p : PersonParts(s, look_of(i))) {
        std::vector<Eigen::Vector3d> v = p.bottom;
        v.insert(v.end(), p.top.begin(), p.top.end());
        solids.push_back(std::move(v));
      }
      // The caster's height in pixels at its depth sets the blur of the shadow's edge.
      const double z = (rot * Eigen::Vector3d(s.position_m.x(), s.position_m.y(), 0) + tr).z();
      const double height_px = z > kNearM ? m.intrinsics.fy * s.height_m / z : 0;
      CastShadow(solids, light.shadow_softness * height_px, 255, &b);
    }
    for (const Tree& tree : scene_.trees) {
      const double z = (rot * CrownCentre(tree, t) + tr).z();
      const double height_px = z > kNearM ? m.intrinsics.fy * 2 * tree.crown_half_height_m / z : 0;
      CastShadow({CrownPoints(tree, t, nullptr)},
                 std::max(1.0, 2 * light.shadow_softness * height_px), 200, &b);
    }
    if (!b.shadow_roi.empty()) {
      int factor[256];  // 8.8 fixed point: 1 - strength s / 255
      for (int s = 0; s < 256; ++s) {
        factor[s] = static_cast<int>(std::lround(256 * (1 - light.shadow_strength * s / 255.0)));
      }
      const cv::Rect& roi = b.shadow_roi;
      for (int y = roi.y; y < roi.y + roi.height; ++y) {
        const uchar* s = b.shadow.ptr<uchar>(y);
        const uchar* ground = takes_shadow_.ptr<uchar>(y);
        cv::Vec3b* px = b.canvas.ptr<cv::Vec3b>(y);
        for (int x = roi.x; x < roi.x + roi.width; ++x) {
          if (s[x] == 0 || ground[x] == 0) continue;
          const int f = factor[s[x]];
          for (int c = 0; c < 3; ++c) px[x][c] = static_cast<uchar>((px[x][c] * f) >> 8);
        }
      }
    }
  }

  // People and crowns, far to near.
  struct Object {
    double depth;
    int kind;  // 0 person, 1 crown
    int index;
  };
  std::vector<Object> objects;
  for (std::size_t i = 0; i < people.size(); ++i) {
    const TargetState& s = people[i];
    const double z =
        (rot * Eigen::Vector3d(s.position_m.x(), s.position_m.y(), 0.5 * s.height_m) + tr).z();
    objects.push_back({z, 0, static_cast<int>(i)});
  }
  for (std::size_t i = 0; i < scene_.trees.size(); ++i) {
    const Tree& tree = scene_.trees[i];
    objects.push_back(
        {(rot * CrownCentre(tree, t) + tr).z() - tree.crown_radius_m, 1, static_cast<int>(i)});
  }
  std::sort(objects.begin(), objects.end(), [](const Object& x, const Object& y) {
    if (x.depth != y.depth) return x.depth > y.depth;
    if (x.kind != y.kind) return x.kind < y.kind;
    return x.index < y.index;
  });
  std::vector<Drawn> drawn;
  for (const Object& o : objects) {
    if (o.kind == 0) {
      const std::size_t i = static_cast<std::size_t>(o.index);
      DrawPerson(people[i], look_of(i), o.index, &b, &drawn);
    } else {
      DrawCrown(scene_.trees[static_cast<std::size_t>(o.index)], t, &b);
    }
  }

  // Ground truth: each drawn person's box (its vertices through the full camera model) and the
  // share of its pixels still showing.
  const cv::Size size = m.image_size;
  std::sort(drawn.begin(), drawn.end(),
            [](const Drawn& x, const Drawn& y) { return x.index < y.index; });
  for (const Drawn& d : drawn) {
    long visible = 0;
    const std::uint16_t id_value = static_cast<std::uint16_t>(d.index + 1);
    for (int y = d.roi.y; y < d.roi.y + d.roi.height; ++y) {
      const std::uint16_t* ids = b.ids.ptr<std::uint16_t>(y);
      const uchar* inside = in_image_.ptr<uchar>(y);
      for (int x = d.roi.x; x < d.roi.x + d.roi.width; ++x) {
        if (ids[x] == id_value && inside[x] != 0) ++visible;
      }
    }
    if (visible == 0 || d.pixels == 0) continue;
    const TargetState& s = people[static_cast<std::size_t>(d.index)];
    TargetTruth truth = Truth(s);
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const Eigen::Vector3d& v : d.vertices) {
      const Eigen::Vector3d pc = rot * v + tr;
      if (distorted_) {
        // Outside the canvas the lens model may fold back: such a vertex only says on which
        // side the body leaves the image.
        const Eigen::Vector2d q = ToCanvas(pc);
        const bool left = q.x()<0, right = q.x()> background_.cols - 1;
        const bool above = q.y()<0, below = q.y()> background_.rows - 1;
        if (left || right || above || below) {
          if (left) x0 = -1e300;
          if (right) x1 = 1e300;
          if (above) y0 = -1e300;
          if (below) y1 = 1e300;
          continue;
        }
      }
      auto p = m.Project(v);
      if (!p.ok()) continue;
      x0 = std::min(x0, p->x());
      y0 = std::min(y0, p->y());
      x1 = std::max(x1, p->x());
      y1 = std::max(y1, p->y());
    }
    x0 = std::max(x0, -0.5);
    y0 = std::max(y0, -0.5);
    x1 = std::min(x1, size.width - 0.5);
    y1 = std::min(y1, size.height - 0.5);
    if (!(x1 > x0) || !(y1 > y0)) continue;
    truth.box_px = cv::Rect2f(static_cast<float>(x0), static_cast<float>(y0),
                              static_cast<float>(x1 - x0), static_cast<float>(y1 - y0));
    truth.visibility = std::min(1.0, static_cast<double>(visible) / static_cast<double>(d.pixels));
    out.truth.push_back(truth);
  }
  std::sort(out.truth.begin(), out.truth.end(),
            [](const TargetTruth& x, const TargetTruth& y) { return x.id < y.id; });

  // The camera: illumination, lens, sensor.
  if (distorted_) {
    cv::remap(b.canvas, out.image, map_fixed_, map_fraction_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
              cv::Scalar::all(0));
  } else {
    out.image = b.canvas;
  }
  const double gain =
      1 + light.illumination_amplitude * std::sin(2 * M_PI * t / light.illumination_period_s);
  if (gain != 1) out.image.convertTo(out.image, -1, gain, 0);
  if (scene_.sensor.noise_sigma > 0) {
    const std::uint64_t h = FrameHash(scene_.seed, index_, frame);
    const cv::Rect window(static_cast<int>(h % kNoisePad), static_cast<int>((h >> 16) % kNoisePad),
                          size.width, size.height);
    cv::add(out.image, noise_plus_(window), out.image);
    cv::subtract(out.image, noise_minus_(window), out.image);
  }
  if (options.mask) {
    cv::Mat ids = b.ids;
    if (distorted_) cv::remap(b.ids, ids, map_float_, cv::noArray(), cv::INTER_NEAREST);
    out.mask = ids > 0;
  }
  return out;
}

}  // namespace campos::engine::sim
