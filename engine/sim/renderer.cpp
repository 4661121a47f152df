#include "engine/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "engine/sim/raster.hpp"
#include "engine/sim/shapes.hpp"

namespace campos::engine::sim {
namespace {

using raster::Bounds;
using raster::ClipNear;
using raster::FillConvex;
using raster::Hull;
using raster::kNearM;
using raster::kNoisePad;
using raster::kTile;
using raster::Shade;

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

namespace {

// looks[i] for people[i]; a missing one (a caller's bug) draws as the default look.
const TargetLook& LookOf(const std::vector<TargetLook>& looks, std::size_t i) {
  static const TargetLook kDefaultLook{};
  return i < looks.size() ? looks[i] : kDefaultLook;
}

}  // namespace

RenderedFrame CameraRenderer::RenderPeople(const std::vector<TargetState>& people,
                                           const std::vector<TargetLook>& looks, long frame,
                                           const RenderOptions& options) const {
  RenderedFrame out;
  out.frame = frame;
  out.time_s = static_cast<double>(frame) / scene_.fps;
  Buffers b;
  b.canvas = background_.clone();
  b.ids = cv::Mat::zeros(background_.size(), CV_16U);
  b.shadow = cv::Mat::zeros(background_.size(), CV_8U);
  // Shadows first: they fall on the ground, under everything else.
  if (scene_.lighting.shadow_strength > 0) DrawShadows(people, looks, out.time_s, &b);
  std::vector<Drawn> drawn = DrawObjects(people, looks, out.time_s, &b);
  out.truth = GroundTruth(people, &drawn, b);
  Expose(b, frame, options, &out);
  return out;
}

void CameraRenderer::DrawShadows(const std::vector<TargetState>& people,
                                 const std::vector<TargetLook>& looks, double t,
                                 Buffers* buffers) const {
  Buffers& b = *buffers;
  const calib::CameraModel& m = camera_.model;
  const Eigen::Matrix3d& rot = m.rotation;
  const Eigen::Vector3d& tr = m.translation;
  const Lighting& light = scene_.lighting;
  for (std::size_t i = 0; i < people.size(); ++i) {
    const TargetState& s = people[i];
    std::vector<std::vector<Eigen::Vector3d>> solids;
    for (const Part& p : PersonParts(s, LookOf(looks, i))) {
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

// People and crowns, far to near; returns the people drawn.
std::vector<CameraRenderer::Drawn> CameraRenderer::DrawObjects(
    const std::vector<TargetState>& people, const std::vector<TargetLook>& looks, double t,
    Buffers* b) const {
  const Eigen::Matrix3d& rot = camera_.model.rotation;
  const Eigen::Vector3d& tr = camera_.model.translation;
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
      DrawPerson(people[i], LookOf(looks, i), o.index, b, &drawn);
    } else {
      DrawCrown(scene_.trees[static_cast<std::size_t>(o.index)], t, b);
    }
  }
  return drawn;
}

// Ground truth: each drawn person's box (its vertices through the full camera model) and the
// share of its pixels still showing, by id.
std::vector<TargetTruth> CameraRenderer::GroundTruth(const std::vector<TargetState>& people,
                                                     std::vector<Drawn>* drawn_people,
                                                     const Buffers& b) const {
  const calib::CameraModel& m = camera_.model;
  const Eigen::Matrix3d& rot = m.rotation;
  const Eigen::Vector3d& tr = m.translation;
  std::vector<Drawn>& drawn = *drawn_people;
  std::vector<TargetTruth> truths;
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
    truths.push_back(truth);
  }
  std::sort(truths.begin(), truths.end(),
            [](const TargetTruth& x, const TargetTruth& y) { return x.id < y.id; });
  return truths;
}

// The camera: illumination, lens, sensor; and the mask when asked for.
void CameraRenderer::Expose(const Buffers& b, long frame, const RenderOptions& options,
                            RenderedFrame* rendered) const {
  RenderedFrame& out = *rendered;
  const Lighting& light = scene_.lighting;
  const double t = out.time_s;
  const cv::Size size = camera_.model.image_size;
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
}

}  // namespace campos::engine::sim
