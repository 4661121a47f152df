#include "engine/sim/world.hpp"

#include <algorithm>
#include <cmath>

namespace campos::engine::sim {
namespace {

constexpr double kMaxStepS = 0.05;        // simulation step, at most
constexpr double kArrivalM = 0.35;        // a waypoint is reached within this distance
constexpr double kMinSeparationM = 0.55;  // centre to centre, never closer
constexpr double kAvoidRangeM = 2.0;      // people react to each other within this distance
constexpr double kObstacleClearM = 0.3;   // kept clear of boxes and trunks
constexpr double kPathClearM = 0.5;       // waypoint legs pass at least this far from boxes
constexpr double kOutsideM = 1.2;         // people enter and leave this far outside the site

// A box's footprint, an oriented rectangle.
struct Obstacle {
  Eigen::Vector2d centre;
  Eigen::Vector2d u;  // unit, along the length
  double half_length = 0;
  double half_width = 0;

  Eigen::Vector2d Local(const Eigen::Vector2d& p) const {
    const Eigen::Vector2d d = p - centre;
    return {d.dot(u), d.x() * -u.y() + d.y() * u.x()};
  }
  bool Inside(const Eigen::Vector2d& p, double inflate) const {
    const Eigen::Vector2d l = Local(p);
    return std::abs(l.x()) < half_length + inflate && std::abs(l.y()) < half_width + inflate;
  }
  Eigen::Vector2d Nearest(const Eigen::Vector2d& p) const {
    const Eigen::Vector2d l = Local(p);
    const double a = std::clamp(l.x(), -half_length, half_length);
    const double b = std::clamp(l.y(), -half_width, half_width);
    return centre + a * u + b * Eigen::Vector2d(-u.y(), u.x());
  }
  // Out of the inflated rectangle through its nearest side.
  Eigen::Vector2d PushOut(const Eigen::Vector2d& p, double inflate) const {
    Eigen::Vector2d l = Local(p);
    const double dx = half_length + inflate - std::abs(l.x());
    const double dy = half_width + inflate - std::abs(l.y());
    if (dx < dy) {
      l.x() = std::copysign(half_length + inflate, l.x() == 0 ? 1.0 : l.x());
    } else {
      l.y() = std::copysign(half_width + inflate, l.y() == 0 ? 1.0 : l.y());
    }
    return centre + l.x() * u + l.y() * Eigen::Vector2d(-u.y(), u.x());
  }
};

struct Agent {
  int id = 0;
  double speed = 1;
  Eigen::Vector2d p = Eigen::Vector2d::Zero();
  Eigen::Vector2d v = Eigen::Vector2d::Zero();
  double heading = 0;
  std::vector<Eigen::Vector2d> path;  // waypoints, then the exit point outside the site
  std::size_t next = 0;
  double stop_until = -1;
  double leg_start = 0;
  double leg_budget = 0;
  int slot = 0;
  bool present = true;
};

double Wrap(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}

class Simulation {
 public:
  explicit Simulation(const Scene& scene) : scene_(scene), rng_(scene.seed) {
    for (const StaticBox& b : scene.boxes) {
      const double yaw = b.yaw_deg * M_PI / 180.0;
      obstacles_.push_back(
          {b.centre_m, {std::cos(yaw), std::sin(yaw)}, 0.5 * b.length_m, 0.5 * b.width_m});
    }
    for (const Tree& t : scene.trees) {
      obstacles_.push_back({t.position_m, {1, 0}, t.trunk_radius_m, t.trunk_radius_m});
    }
  }

  void Run(std::vector<std::vector<TargetState>>* frames, std::vector<TargetLook>* looks) {
    const long count = scene_.FrameCount();
    const int substeps = static_cast<int>(std::ceil((1.0 / scene_.fps) / kMaxStepS - 1e-9));
    const double dt = 1.0 / scene_.fps / std::max(1, substeps);
    respawn_at_.assign(static_cast<std::size_t>(scene_.targets.count), -1.0);
    for (int s = 0; s < scene_.targets.count; ++s) Spawn(s, /*inside=*/true, 0);
    frames->reserve(static_cast<std::size_t>(count));
    double t = 0;
    for (long k = 0; k < count; ++k) {
      frames->push_back(Snapshot());
      for (int i = 0; i < std::max(1, substeps); ++i) {
        Step(t, dt);
        t += dt;
      }
    }
    *looks = std::move(looks_);
  }

 private:
  double U(double lo, double hi) { return UniformReal(rng_, lo, hi); }

  bool Free(const Eigen::Vector2d& p, double inflate) const {
    for (const Obstacle& o : obstacles_) {
      if (o.Inside(p, inflate)) return false;
    }
    return true;
  }

  bool SegmentClear(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
    const double length = (b - a).norm();
    const int n = std::max(2, static_cast<int>(std::ceil(length / 0.2)));
    for (int i = 0; i <= n; ++i) {
      if (!Free(a + (b - a) * (static_cast<double>(i) / n), kPathClearM)) return false;
    }
    return true;
  }

  Eigen::Vector2d RandomSitePoint() {
    const double m = std::min(0.7, 0.25 * std::min(scene_.site.size_x_m, scene_.site.size_y_m));
    Eigen::Vector2d p;
    for (int attempt = 0; attempt < 200; ++attempt) {
      p = {U(m, scene_.site.size_x_m - m), U(m, scene_.site.size_y_m - m)};
      if (Free(p, kPathClearM + 0.1)) return p;
    }
    return p;
  }

  // A point kOutsideM outside a random edge, chosen with probability proportional to length.
  Eigen::Vector2d RandomOutsidePoint() {
    const double w = scene_.site.size_x_m;
    const double h = scene_.site.size_y_m;
    double s = U(0, 2 * (w + h));
    auto along = [](double x, double len) { return std::clamp(x, 0.1 * len, 0.9 * len); };
    if (s < w) return {along(s, w), -kOutsideM};
    s -= w;
    if (s < h) return {w + kOutsideM, along(s, h)};
    s -= h;
    if (s < w) return {along(s, w), h + kOutsideM};
    s -= w;
    return {-kOutsideM, along(s, h)};
  }

  // The next waypoint from `from`: on the site, at least 3 m away, reachable in a straight line.
  Eigen::Vector2d NextWaypoint(const Eigen::Vector2d& from) {
    Eigen::Vector2d best = RandomSitePoint();
    for (int attempt = 0; attempt < 100; ++attempt) {
      const Eigen::Vector2d p = RandomSitePoint();
      if ((p - from).norm() >= 3 && SegmentClear(from, p)) return p;
      if (attempt == 0) best = p;
    }
    return best;
  }

  Eigen::Vector2d ExitFrom(const Eigen::Vector2d& from) {
    Eigen::Vector2d p = RandomOutsidePoint();
    for (int attempt = 0; attempt < 100; ++attempt) {
      if (SegmentClear(from, p)) return p;
      p = RandomOutsidePoint();
    }
    return p;
  }

  TargetLook NewLook(int id) {
    const TargetOptions& o = scene_.targets;
    TargetLook look;
    look.height_m = U(o.min_height_m, o.max_height_m);
    look.shoulder_half_width_m = 0.115 * look.height_m + U(-0.012, 0.012);
    look.torso_half_depth_m = 0.12 + U(-0.012, 0.012);
    if (!o.colours_bgr.empty()) {
      look.torso_bgr = o.colours_bgr[static_cast<std::size_t>(id - 1) % o.colours_bgr.size()];
    } else {
      look.torso_bgr = HsvToBgr(U(0, 360), U(0.35, 0.9), U(0.35, 0.95));
    }
    static const cv::Scalar kLegs[] = {{110, 70, 40},   {40, 40, 45}, {90, 90, 95},
                                       {120, 160, 185}, {60, 50, 30}, {150, 110, 70}};
    static const cv::Scalar kSkin[] = {
        {150, 175, 225}, {120, 150, 200}, {80, 110, 160}, {60, 80, 115}, {140, 160, 205}};
    static const cv::Scalar kHair[] = {
        {20, 25, 30}, {30, 45, 70}, {70, 120, 170}, {130, 130, 135}, {25, 30, 50}};
    look.legs_bgr = kLegs[UniformInt(rng_, 0, 5)];
    look.skin_bgr = kSkin[UniformInt(rng_, 0, 4)];
    look.hair_bgr = kHair[UniformInt(rng_, 0, 4)];
    return look;
  }

  void Spawn(int slot, bool inside, double t) {
    const TargetOptions& o = scene_.targets;
    Agent a;
    a.id = static_cast<int>(agents_.size()) + 1;
    a.slot = slot;
    a.speed = U(o.min_speed_mps, o.max_speed_mps);
    looks_.push_back(NewLook(a.id));
    if (inside) {
      // Somewhere free, away from the others.
      for (int attempt = 0; attempt < 200; ++attempt) {
        a.p = RandomSitePoint();
        bool clear = true;
        for (const Agent& b : agents_) {
          if (b.present && (b.p - a.p).norm() < 1.0) clear = false;
        }
        if (clear) break;
      }
    } else {
      a.p = RandomOutsidePoint();
    }
    const int n = UniformInt(rng_, o.min_waypoints, o.max_waypoints);
    Eigen::Vector2d from = a.p;
    for (int i = 0; i < n; ++i) {
      a.path.push_back(NextWaypoint(from));
      from = a.path.back();
    }
    a.path.push_back(ExitFrom(from));
    a.heading = std::atan2(a.path[0].y() - a.p.y(), a.path[0].x() - a.p.x());
    StartLeg(&a, t);
    agents_.push_back(a);
  }

  void StartLeg(Agent* a, double t) {
    a->leg_start = t;
    a->leg_budget = 3 * (a->path[a->next] - a->p).norm() / a->speed + 10;
  }

  bool Stopped(const Agent& a, double t) const { return t < a.stop_until; }

  void Step(double t, double dt) {
    for (std::size_t s = 0; s < respawn_at_.size(); ++s) {
      if (respawn_at_[s] >= 0 && t >= respawn_at_[s]) {
        respawn_at_[s] = -1;
        Spawn(static_cast<int>(s), /*inside=*/false, t);
      }
    }
    // Velocities from the positions at the start of the step (every agent sees the same world).
    std::vector<Eigen::Vector2d> velocity(agents_.size(), Eigen::Vector2d::Zero());
    for (std::size_t i = 0; i < agents_.size(); ++i) {
      const Agent& a = agents_[i];
      if (!a.present || Stopped(a, t)) continue;
      const Eigen::Vector2d to_goal = a.path[a.next] - a.p;
      const double dist = to_goal.norm();
      const Eigen::Vector2d dir =
          dist > 1e-9 ? Eigen::Vector2d(to_goal / dist) : Eigen::Vector2d(1, 0);
      const Eigen::Vector2d right(dir.y(), -dir.x());
      Eigen::Vector2d v = dir * a.speed;
      for (std::size_t j = 0; j < agents_.size(); ++j) {
        const Agent& b = agents_[j];
        if (j == i || !b.present) continue;
        const Eigen::Vector2d d = a.p - b.p;
        const double r = d.norm();
        if (r >= kAvoidRangeM || r < 1e-9) continue;
        const double w = (kAvoidRangeM - r) / kAvoidRangeM;  // 0 at the range, 1 on contact
        const double ahead = dir.dot(-d / r);                // 1: b is straight ahead
        if (ahead > -0.3 || r < 0.8) v += d / r * (w * a.speed * 0.8);
        if (ahead > 0.5) v += right * (w * a.speed * 0.6);  // keep right, pass the other by
      }
      for (const Obstacle& o : obstacles_) {
        const Eigen::Vector2d d = a.p - o.Nearest(a.p);
        const double r = d.norm();
        if (r < 0.8 && r > 1e-9) v += d / r * ((0.8 - r) / 0.8 * a.speed);
      }
      const double n = v.norm();
      if (n > 1.3 * a.speed) v *= 1.3 * a.speed / n;
      velocity[i] = v;
    }
    for (std::size_t i = 0; i < agents_.size(); ++i) {
      Agent& a = agents_[i];
      if (!a.present) continue;
      a.v = velocity[i];
      a.p += a.v * dt;
    }
    // Hard separation: people never overlap; a standing person is not pushed.
    for (std::size_t i = 0; i < agents_.size(); ++i) {
      for (std::size_t j = i + 1; j < agents_.size(); ++j) {
        Agent& a = agents_[i];
        Agent& b = agents_[j];
        if (!a.present || !b.present) continue;
        Eigen::Vector2d d = a.p - b.p;
        double r = d.norm();
        if (r >= kMinSeparationM) continue;
        if (r < 1e-9) {
          d = {1, 0};
          r = 1e-9;
        }
        const double gap = kMinSeparationM - r;
        const bool a_moves = !Stopped(a, t);
        const bool b_moves = !Stopped(b, t);
        const double share_a = a_moves && b_moves ? 0.5 : (a_moves ? 1.0 : 0.0);
        const double share_b = a_moves && b_moves ? 0.5 : (b_moves ? 1.0 : 0.0);
        a.p += d / r * (gap * share_a);
        b.p -= d / r * (gap * share_b);
      }
    }
    for (Agent& a : agents_) {
      if (!a.present) continue;
      for (const Obstacle& o : obstacles_) {
        if (o.Inside(a.p, kObstacleClearM)) a.p = o.PushOut(a.p, kObstacleClearM);
      }
      if (a.v.norm() > 0.05) {
        const double turn = Wrap(std::atan2(a.v.y(), a.v.x()) - a.heading);
        a.heading = Wrap(a.heading + std::clamp(turn, -4 * dt, 4 * dt));
      }
      if (Stopped(a, t + dt)) continue;
      const bool exit_leg = a.next + 1 == a.path.size();
      const bool arrived = (a.path[a.next] - a.p).norm() < kArrivalM;
      const bool late = t + dt - a.leg_start > a.leg_budget;
      if (exit_leg && (arrived || late)) {
        if (arrived) {
          a.present = false;
          const TargetOptions& o = scene_.targets;
          respawn_at_[static_cast<std::size_t>(a.slot)] =
              t + dt + U(o.min_respawn_s, o.max_respawn_s);
        } else {
          a.path.back() = ExitFrom(a.p);  // stuck on the way out: another way out
          StartLeg(&a, t + dt);
        }
      } else if (arrived || late) {
        ++a.next;
        if (arrived && U(0, 1) < scene_.targets.stop_probability) {
          a.stop_until = t + dt + U(scene_.targets.min_stop_s, scene_.targets.max_stop_s);
        }
        StartLeg(&a, std::max(t + dt, a.stop_until));
      }
    }
  }

  std::vector<TargetState> Snapshot() const {
    std::vector<TargetState> out;
    for (const Agent& a : agents_) {
      if (!a.present) continue;
      TargetState s;
      s.id = a.id;
      s.position_m = a.p;
      s.heading_rad = a.heading;
      s.height_m = looks_[static_cast<std::size_t>(a.id - 1)].height_m;
      s.speed_mps = a.v.norm();
      s.on_site = a.p.x() >= 0 && a.p.x() <= scene_.site.size_x_m && a.p.y() >= 0 &&
                  a.p.y() <= scene_.site.size_y_m;
      out.push_back(s);
    }
    return out;  // agents_ are in id order
  }

  const Scene& scene_;
  std::mt19937 rng_;
  std::vector<Obstacle> obstacles_;
  std::vector<Agent> agents_;
  std::vector<TargetLook> looks_;
  std::vector<double> respawn_at_;  // per slot: when its next person enters; -1: occupied
};

}  // namespace

double UniformReal(std::mt19937& rng, double lo, double hi) {
  // 53 random bits from two 32-bit draws, as a fraction in [0, 1).
  const std::uint64_t a = rng() >> 5;  // 27 bits
  const std::uint64_t b = rng() >> 6;  // 26 bits
  const double u =
      (static_cast<double>(a) * 67108864.0 + static_cast<double>(b)) / 9007199254740992.0;
  return lo + (hi - lo) * u;
}

int UniformInt(std::mt19937& rng, int lo, int hi) {
  if (hi <= lo) return lo;
  const double u = UniformReal(rng, 0, 1);
  return std::min(hi, lo + static_cast<int>(u * (hi - lo + 1)));
}

cv::Scalar HsvToBgr(double h_deg, double s, double v) {
  const double h = std::fmod(std::fmod(h_deg, 360.0) + 360.0, 360.0) / 60.0;
  const double c = v * s;
  const double x = c * (1 - std::abs(std::fmod(h, 2.0) - 1));
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(h)) {
    case 0:
      r = c, g = x;
      break;
    case 1:
      r = x, g = c;
      break;
    case 2:
      g = c, b = x;
      break;
    case 3:
      g = x, b = c;
      break;
    case 4:
      r = x, b = c;
      break;
    default:
      r = c, b = x;
      break;
  }
  const double m = v - c;
  return {255 * (b + m), 255 * (g + m), 255 * (r + m)};
}

Result<World> World::Simulate(const Scene& scene) {
  std::string error;
  if (!scene.IsValid(&error)) return InvalidArgument(error);
  World world;
  world.fps_ = scene.fps;
  Simulation(scene).Run(&world.frames_, &world.looks_);
  return world;
}

}  // namespace campos::engine::sim
