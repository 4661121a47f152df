// The track store's sustained write rate (issue 11, "Load": SQLite >= 50k points/s), against the
// floor SQLite sets on this disk, measured in the same run:
//   1. baseline: the same rows inserted straight into track_points (the same schema, WAL,
//      synchronous=NORMAL, one prepared statement, one transaction per batch of the writer's
//      size): what SQLite itself can do, without tracks, cameras, queueing or a thread;
//   2. the writer: a producer submits the points of `tracks` live tracks (one point per track
//      per tick, 1-2 cameras each, as fusion does) as fast as the writer's queue takes them, on
//      its own thread; over repeated 1 s windows, points committed per second.
// It prints medians over the windows and the ratio of the writer to the baseline, one markdown
// table. Speed depends on the machine and its disk: read the ratio.
//   store_bench [seconds=10] [tracks=200] [dir=PATH]
#include <sqlite3.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "server/store/migrations.hpp"
#include "server/store/sqlite.hpp"
#include "server/store/track_writer.hpp"

namespace {

using campos::server::store::Database;
using campos::server::store::TrackPoint;
using campos::server::store::TrackWriter;
using Clock = std::chrono::steady_clock;

struct Options {
  double seconds = 10;
  int tracks = 200;
  std::string dir;
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

[[noreturn]] void Die(const std::string& what) {
  std::fprintf(stderr, "store_bench: %s\n", what.c_str());
  std::exit(1);
}

std::unique_ptr<Database> OpenMigrated(const std::string& path) {
  auto db = Database::Open(path);
  if (!db.ok()) Die(db.status().message());
  auto applied =
      campos::server::store::ApplyMigrations(db->get(), campos::server::store::BuiltinMigrations());
  if (!applied.ok()) Die(applied.status().message());
  return std::move(*db);
}

TrackPoint MakePoint(std::int64_t track, std::int64_t t_ms) {
  TrackPoint p;
  p.track_id = track;
  p.time_ms = t_ms;
  p.x_m = 0.01 * static_cast<double>(t_ms % 2000) + static_cast<double>(track % 20);
  p.y_m = 0.5 * static_cast<double>(track % 30);
  p.cov_xx = p.cov_yy = 0.04;
  p.cov_xy = 0.001;
  p.height_m = 1.7;
  p.cameras = track % 3 == 0 ? std::vector<std::int64_t>{1, 2} : std::vector<std::int64_t>{1};
  return p;
}

// 1. Straight inserts: points per second over 1 s windows.
std::vector<double> Baseline(const std::string& path, const Options& o, std::size_t batch) {
  auto db = OpenMigrated(path);
  // The writer's tracks rows exist before its points; here the points need their tracks too.
  {
    campos::server::store::Transaction tx(db.get());
    for (int t = 1; t <= o.tracks; ++t) {
      if (!db->Exec("INSERT INTO tracks (id, start_ms, last_ms, min_x, min_y, max_x, max_y) "
                    "VALUES (" +
                    std::to_string(t) + ", 0, 0, 0, 0, 0, 0)")
               .ok()) {
        Die("baseline: cannot insert the tracks");
      }
    }
    if (!tx.Commit().ok()) Die("baseline: commit");
  }
  sqlite3_stmt* insert = nullptr;
  if (sqlite3_prepare_v2(db->handle(),
                         "INSERT INTO track_points (track_id, t_ms, x, y, cov_xx, cov_xy, "
                         "cov_yy, height, cameras) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
                         -1, &insert, nullptr) != SQLITE_OK) {
    Die("baseline: prepare");
  }
  std::vector<double> rates;
  std::int64_t tick = 1;
  auto end = Clock::now() + std::chrono::duration<double>(o.seconds);
  auto window_start = Clock::now();
  long window_points = 0;
  while (Clock::now() < end) {
    if (!db->Exec("BEGIN").ok()) Die("baseline: begin");
    for (std::size_t i = 0; i < batch; ++i) {
      std::int64_t track = 1 + static_cast<std::int64_t>(i % static_cast<std::size_t>(o.tracks));
      if (i > 0 && track == 1) ++tick;
      TrackPoint p = MakePoint(track, tick * 100);
      sqlite3_bind_int64(insert, 1, p.track_id);
      sqlite3_bind_int64(insert, 2, p.time_ms);
      sqlite3_bind_double(insert, 3, p.x_m);
      sqlite3_bind_double(insert, 4, p.y_m);
      sqlite3_bind_double(insert, 5, p.cov_xx);
      sqlite3_bind_double(insert, 6, p.cov_xy);
      sqlite3_bind_double(insert, 7, p.cov_yy);
      sqlite3_bind_double(insert, 8, p.height_m);
      sqlite3_bind_text(insert, 9, p.cameras.size() == 2 ? "1,2" : "1", -1, SQLITE_STATIC);
      if (sqlite3_step(insert) != SQLITE_DONE)
        Die(std::string("baseline: ") + sqlite3_errmsg(db->handle()));
      sqlite3_reset(insert);
    }
    ++tick;
    if (!db->Exec("COMMIT").ok()) Die("baseline: commit");
    window_points += static_cast<long>(batch);
    auto now = Clock::now();
    double elapsed = std::chrono::duration<double>(now - window_start).count();
    if (elapsed >= 1.0) {
      rates.push_back(static_cast<double>(window_points) / elapsed);
      window_points = 0;
      window_start = now;
    }
  }
  sqlite3_finalize(insert);
  return rates;
}

struct WriterFigures {
  std::vector<double> rates;
  double p50_batch_ms = 0, p99_batch_ms = 0;
  double mean_batch_points = 0;
  long dropped = 0, errors = 0, written = 0;
};

// 2. The TrackWriter, fed by a producer thread as fast as its queue takes points.
WriterFigures Writer(const std::string& path, const Options& o) {
  OpenMigrated(path);  // migrated, then closed: the writer opens its own connection
  campos::server::store::TrackWriterOptions options;
  options.retention_days = 0;
  auto writer = TrackWriter::Open(path, options, nullptr);
  if (!writer.ok()) Die(writer.status().message());
  TrackWriter& w = **writer;
  std::atomic<bool> stop{false};
  // Keep the queue well below its bound, so that nothing is dropped: the rate measured is what
  // the writer commits, not what the producer offers.
  const std::size_t high_water = options.max_queue_points / 4;
  std::thread producer([&] {
    std::int64_t tick = 1;
    std::vector<TrackPoint> points;
    while (!stop.load()) {
      if (w.Stats().queue_depth > high_water) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
      points.clear();
      for (int t = 1; t <= o.tracks; ++t) points.push_back(MakePoint(t, tick * 100));
      ++tick;
      w.Submit(std::move(points));
      points = {};
    }
  });
  WriterFigures f;
  auto end = Clock::now() + std::chrono::duration<double>(o.seconds);
  long last_written = w.Stats().points_written;
  long last_batches = w.Stats().batches;
  auto last = Clock::now();
  std::vector<double> p50s, p99s;
  long total_batches = 0, total_points = 0;
  while (Clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    auto stats = w.Stats();
    auto now = Clock::now();
    double elapsed = std::chrono::duration<double>(now - last).count();
    f.rates.push_back(static_cast<double>(stats.points_written - last_written) / elapsed);
    total_points += stats.points_written - last_written;
    total_batches += stats.batches - last_batches;
    last_written = stats.points_written;
    last_batches = stats.batches;
    last = now;
    p50s.push_back(stats.p50_write_ms);
    p99s.push_back(stats.p99_write_ms);
  }
  stop = true;
  producer.join();
  w.Stop();
  auto stats = w.Stats();
  f.p50_batch_ms = Median(p50s);
  f.p99_batch_ms = Median(p99s);
  f.mean_batch_points = total_batches > 0
                            ? static_cast<double>(total_points) / static_cast<double>(total_batches)
                            : 0;
  f.dropped = stats.points_dropped;
  f.errors = stats.write_errors;
  f.written = stats.points_written;
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto eq = a.find('=');
    std::string key = a.substr(0, eq);
    std::string value = eq == std::string::npos ? "" : a.substr(eq + 1);
    if (key == "seconds") {
      o.seconds = std::atof(value.c_str());
    } else if (key == "tracks") {
      o.tracks = std::atoi(value.c_str());
    } else if (key == "dir") {
      o.dir = value;
    } else {
      std::fprintf(stderr, "usage: store_bench [seconds=10] [tracks=200] [dir=PATH]\n");
      return 2;
    }
  }
  if (o.seconds < 2 || o.tracks < 1) Die("seconds must be >= 2 and tracks >= 1");
  namespace fs = std::filesystem;
  fs::path dir = o.dir.empty() ? fs::temp_directory_path() /
                                     ("campos-store-bench-" + std::to_string(::getpid()))
                               : fs::path(o.dir);
  fs::create_directories(dir);
  WriterFigures writer = Writer((dir / "writer.db").string(), o);
  // The baseline's batch: the writer's own mean batch, so both commit alike.
  auto batch = static_cast<std::size_t>(std::max(1.0, writer.mean_batch_points));
  std::vector<double> baseline = Baseline((dir / "baseline.db").string(), o, batch);
  if (o.dir.empty()) fs::remove_all(dir);

  double w = Median(writer.rates);
  double b = Median(baseline);
  std::printf("| # | measurement | setting | figure |\n|---|---|---|---|\n");
  std::printf(
      "| 1 | SQLite alone: straight inserts into track_points, points/s (median of %zu 1 s "
      "windows) | batches of %zu, WAL, synchronous=NORMAL | %.0f |\n",
      baseline.size(), batch, b);
  std::printf(
      "| 2 | the track writer: points committed/s (median of %zu 1 s windows) | %d live tracks, "
      "its own thread, 250 ms batches at most | **%.0f** |\n",
      writer.rates.size(), o.tracks, w);
  std::printf("| 2 | the writer's ratio to SQLite alone | the same | %.2f |\n", b > 0 ? w / b : 0);
  std::printf(
      "| 2 | batch commit p50 / p99 (ms); mean points per batch | the same | %.1f / %.1f; %.0f |\n",
      writer.p50_batch_ms, writer.p99_batch_ms, writer.mean_batch_points);
  std::printf("| 2 | points written in all; dropped; write errors | the same | %ld; %ld; %ld |\n",
              writer.written, writer.dropped, writer.errors);
  return 0;
}
