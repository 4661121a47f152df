// Fills a SQLite file with stored tracks at the demo's density, through the server's own
// TrackWriter (the file the history benchmark serves; scripts/bench-history).
//
// The density is what a real demo run stored (`campos serve --demo true` with PETS for 61 min on
// this machine, 2026-12-20, then GET /api/v1/tracks: 6579 tracks, 238333 points in 3658 s): 6474
// tracks and 234500 points an hour, at the stream's 10 Hz. Tracks start as a Poisson process; a
// track's length is exponential with the mean that gives those points (36 points, 3.6 s), at most
// 120 s; it walks at about 1.3 m/s from
// a random start in the demo's extent (x -3..65 m, y -1..31 m), seen by one or two cameras of 5.
// Every track ends (an end event 200 ms after its last point). The last point is at `end_ms`.
//   history_fill PATH HOURS [end_ms=now] [tracks_per_hour=6474] [points_per_hour=234500]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <queue>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "server/store/migrations.hpp"
#include "server/store/sqlite.hpp"
#include "server/store/track_writer.hpp"

namespace {

using campos::server::store::TrackEnd;
using campos::server::store::TrackPoint;
using campos::server::store::TrackWriter;

[[noreturn]] void Die(const std::string& what) {
  std::fprintf(stderr, "history_fill: %s\n", what.c_str());
  std::exit(1);
}

struct Walker {
  std::int64_t id = 0;
  std::int64_t next_ms = 0, last_ms = 0;
  double x = 0, y = 0, heading = 0;
  std::vector<std::int64_t> cameras;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) Die("usage: history_fill PATH HOURS [end_ms] [tracks_per_hour] [points_per_hour]");
  const std::string path = argv[1];
  const double hours = std::atof(argv[2]);
  const std::int64_t end_ms = argc > 3 ? std::atoll(argv[3])
                                       : std::chrono::duration_cast<std::chrono::milliseconds>(
                                             std::chrono::system_clock::now().time_since_epoch())
                                             .count();
  const double tracks_per_hour = argc > 4 ? std::atof(argv[4]) : 6474;
  const double points_per_hour = argc > 5 ? std::atof(argv[5]) : 234500;
  if (!(hours > 0) || !(tracks_per_hour > 0) || !(points_per_hour > tracks_per_hour)) {
    Die("hours, tracks and points per hour must be positive, points above tracks");
  }
  constexpr std::int64_t kPeriodMs = 100;  // 10 Hz, the default stream rate
  const double mean_points = points_per_hour / tracks_per_hour;
  const std::int64_t start_ms = end_ms - static_cast<std::int64_t>(hours * 3'600'000);

  {
    auto db = campos::server::store::Database::Open(path);
    if (!db.ok()) Die(db.status().message());
    auto migrated = campos::server::store::ApplyMigrations(
        db->get(), campos::server::store::BuiltinMigrations());
    if (!migrated.ok()) Die(migrated.status().message());
  }
  campos::server::store::TrackWriterOptions options;
  options.retention_days = 0;
  options.max_queue_points = 2'000'000;
  auto writer = TrackWriter::Open(path, options, nullptr);
  if (!writer.ok()) Die(writer.status().message());

  std::mt19937_64 rng(19);
  std::exponential_distribution<double> gap(tracks_per_hour / 3'600'000.0);  // per ms
  std::exponential_distribution<double> length(1.0 / mean_points);
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> turn(0, 0.15);

  std::vector<Walker> live;
  std::int64_t next_id = 1;
  double next_start = static_cast<double>(start_ms);
  long points = 0, tracks = 0;
  std::vector<TrackPoint> batch;
  std::vector<TrackEnd> ends;
  // Tick by tick at 10 Hz: start the tracks due, move and store every live one, end the done.
  for (std::int64_t t = start_ms; t <= end_ms; t += kPeriodMs) {
    while (next_start <= static_cast<double>(t)) {
      Walker w;
      w.id = next_id++;
      auto n = static_cast<std::int64_t>(std::min(1200.0, 1 + std::floor(length(rng))));
      w.last_ms = std::min(end_ms, t + (n - 1) * kPeriodMs);
      w.x = -3 + 68 * unit(rng);
      w.y = -1 + 32 * unit(rng);
      w.heading = 2 * M_PI * unit(rng);
      w.cameras = {1 + static_cast<std::int64_t>(unit(rng) * 5)};
      if (unit(rng) < 0.9) w.cameras.push_back(1 + (w.cameras[0] % 5));
      std::sort(w.cameras.begin(), w.cameras.end());
      live.push_back(std::move(w));
      ++tracks;
      next_start += gap(rng);
    }
    for (Walker& w : live) {
      TrackPoint p;
      p.track_id = w.id;
      p.time_ms = t;
      p.x_m = w.x;
      p.y_m = w.y;
      p.cov_xx = p.cov_yy = 0.04;
      p.cov_xy = 0.002;
      p.height_m = 1.7;
      p.cameras = w.cameras;
      batch.push_back(std::move(p));
      w.heading += turn(rng);
      w.x += 0.13 * std::cos(w.heading);
      w.y += 0.13 * std::sin(w.heading);
    }
    std::erase_if(live, [&](const Walker& w) {
      if (w.last_ms > t) return false;
      ends.push_back({w.id, std::min(end_ms, t + 200)});
      return true;
    });
    if (batch.size() >= 20000 || t + kPeriodMs > end_ms) {
      points += static_cast<long>(batch.size());
      (*writer)->Submit(std::move(batch), std::move(ends));
      batch.clear();
      ends.clear();
      // Keep the queue short: wait while the writer is behind.
      while ((*writer)->Stats().queue_depth > 200000) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
  }
  (*writer)->Flush();
  auto stats = (*writer)->Stats();
  if (!stats.last_error.empty()) Die(stats.last_error);
  std::printf(
      "{\"path\": \"%s\", \"hours\": %g, \"from_ms\": %lld, \"to_ms\": %lld, \"tracks\": %ld, "
      "\"points\": %ld, \"dropped\": %ld}\n",
      path.c_str(), hours, static_cast<long long>(start_ms), static_cast<long long>(end_ms), tracks,
      points, stats.points_dropped);
  return 0;
}
