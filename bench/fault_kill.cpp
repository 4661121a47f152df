// Fault campaign (issue 11, "Faults: process"): `campos serve` on the demo site (its simulated
// cameras; several cameras ingesting, fusion writing points) is killed with SIGKILL, 20 times
// by default, each after a random few seconds of streaming, and started again on the same file.
// A WebSocket client records every (track, time) the server streamed. After each kill:
//   - the database must pass PRAGMA integrity_check;
//   - every streamed point must be stored but for those of the last moments before the kill:
//     the figure is the span from the oldest missing point to the last streamed message, which
//     the writer's batching bounds (a batch commits at most 250 ms after its first point, plus
//     the commit itself);
//   - the restarted service must stream positions again.
// One markdown table; exit 1 when a run breaks one of these (integrity, a restart, or a missing
// point older than bound_ms before the last message).
//   fault_kill [runs=20] [bound_ms=250] [seed=1]
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/support/campos_process.hpp"
#include "tests/support/sqlite_query.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/ws_client.hpp"

namespace {

using campos::testing::CamposServer;
using campos::testing::TempDir;
using campos::testing::WsClient;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

// Which of `points` (track, t_ms) the database holds.
std::set<std::pair<std::int64_t, std::int64_t>> Stored(
    const std::string& path, const std::set<std::pair<std::int64_t, std::int64_t>>& points) {
  std::set<std::pair<std::int64_t, std::int64_t>> found;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return found;
  }
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "SELECT 1 FROM track_points WHERE track_id = ?1 AND t_ms = ?2", -1, &st,
                     nullptr);
  for (const auto& [track, t] : points) {
    sqlite3_bind_int64(st, 1, track);
    sqlite3_bind_int64(st, 2, t);
    if (sqlite3_step(st) == SQLITE_ROW) found.insert({track, t});
    sqlite3_reset(st);
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return found;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  auto i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 20;
  double bound_ms = 250;
  unsigned seed = 1;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("runs=", 0) == 0) {
      runs = std::stoi(a.substr(5));
    } else if (a.rfind("bound_ms=", 0) == 0) {
      bound_ms = std::stod(a.substr(9));
    } else if (a.rfind("seed=", 0) == 0) {
      seed = static_cast<unsigned>(std::stoul(a.substr(5)));
    } else {
      std::fprintf(stderr, "usage: fault_kill [runs=20] [bound_ms=250] [seed=1]\n");
      return 2;
    }
  }
  TempDir dir;
  const std::string db = dir.File("campos.db");
  const std::vector<std::string> args = {
      "--demo", "--demo-video", dir.File("none.avi"), "--workers", "2", "--rate-limit", "0"};
  std::mt19937 random(seed);
  std::uniform_int_distribution<int> stream_ms(3000, 9000);

  std::vector<double> missing_span_ms, restart_s;
  long streamed_total = 0, missing_total = 0, worst_missing = 0;
  int failures = 0;
  for (int run = 1; run <= runs; ++run) {
    std::string failure;
    const auto started = Clock::now();
    auto server = CamposServer::Start(db, args, {}, &failure);
    if (server == nullptr) {
      std::fprintf(stderr, "run %d: the server did not start again:\n%s\n", run, failure.c_str());
      ++failures;
      break;
    }
    WsClient ws(server->port(), "/api/v1/stream");
    if (!ws.connected()) {
      std::fprintf(stderr, "run %d: no WebSocket\n", run);
      ++failures;
      break;
    }
    // Streaming again: the first positions message with targets.
    std::set<std::pair<std::int64_t, std::int64_t>> streamed;
    std::int64_t last_time = 0;
    bool resumed = false;
    auto record = [&](const json& m) {
      if (m.value("type", "") != "positions" || m["targets"].empty()) return false;
      const std::int64_t t = m["time"].get<std::int64_t>();
      for (const json& target : m["targets"])
        streamed.insert({target["id"].get<std::int64_t>(), t});
      last_time = std::max(last_time, t);
      return true;
    };
    const auto resume_deadline = Clock::now() + std::chrono::seconds(120);
    while (!resumed && Clock::now() < resume_deadline && !ws.closed()) {
      auto text = ws.Read(std::chrono::milliseconds(500));
      if (text) resumed = record(json::parse(*text));
    }
    if (!resumed) {
      std::fprintf(stderr, "run %d: no positions after the restart\n%s\n", run,
                   server->Log().c_str());
      ++failures;
      break;
    }
    restart_s.push_back(std::chrono::duration<double>(Clock::now() - started).count());
    // Stream for a while, then kill -9 in the middle of it.
    const auto kill_at = Clock::now() + std::chrono::milliseconds(stream_ms(random));
    while (Clock::now() < kill_at) {
      auto text = ws.Read(std::chrono::milliseconds(50));
      if (text) record(json::parse(*text));
    }
    server->Stop(SIGKILL);
    // Messages already in this client's socket were sent before the kill: they count too.
    while (auto text = ws.Read(std::chrono::milliseconds(200))) record(json::parse(*text));

    const std::string integrity = campos::testing::QueryText(db, "PRAGMA integrity_check");
    auto stored = Stored(db, streamed);
    std::int64_t oldest_missing = last_time + 1;
    long missing = 0;
    for (const auto& p : streamed) {
      if (stored.count(p) == 0) {
        ++missing;
        oldest_missing = std::min(oldest_missing, p.second);
      }
    }
    const double span = missing > 0 ? static_cast<double>(last_time - oldest_missing) : 0;
    missing_span_ms.push_back(span);
    streamed_total += static_cast<long>(streamed.size());
    missing_total += missing;
    worst_missing = std::max(worst_missing, missing);
    const bool ok = integrity == "ok" && span <= bound_ms;
    std::fprintf(stderr,
                 "run %d: streamed %zu points, missing %ld (the oldest %.0f ms before the last "
                 "message); integrity_check %s; positions %.1f s after the start%s\n",
                 run, streamed.size(), missing, span, integrity.c_str(), restart_s.back(),
                 ok ? "" : "  <-- FAILED");
    if (!ok) ++failures;
  }
  std::printf("| measurement | figure |\n|---|---|\n");
  std::printf(
      "| kill -9 runs (demo site, 4 simulated cameras, 2 workers; 3-9 s of streaming each) | %zu "
      "of %d |\n",
      missing_span_ms.size(), runs);
  std::printf("| runs failing integrity_check, a restart or the bound | **%d** |\n", failures);
  std::printf("| points streamed in all; not stored | %ld; %ld (at most %ld in one run) |\n",
              streamed_total, missing_total, worst_missing);
  std::printf(
      "| span of the missing points before the last message, p50 / max (ms; bound %.0f) | %.0f / "
      "**%.0f** |\n",
      bound_ms, Percentile(missing_span_ms, 0.5), Percentile(missing_span_ms, 1.0));
  std::printf("| start to the first positions again, p50 / max (s) | %.1f / %.1f |\n",
              Percentile(restart_s, 0.5), Percentile(restart_s, 1.0));
  return failures == 0 ? 0 : 1;
}
