// The harness that service_bench's measurements share (bench/service_bench.cpp says what each
// measures): its options, a simulated stream, the service started fresh for each measurement,
// process and statistics helpers, and the output table. The fan-out clients are in
// service_bench_fanout.cpp.
#pragma once

#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

//   service_bench [quick] [key=value ...]   (keys: see Usage())
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "tests/support/campos_process.hpp"
#include "tests/support/http_client.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/ws_client.hpp"

namespace campos::bench {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using campos::testing::CamposServer;
using campos::testing::Http;
using campos::testing::HttpReply;
using nlohmann::json;
using SteadyClock = std::chrono::steady_clock;

// The targets of issue 8 are stated for 2 cores at 768x576 and 25 fps.
constexpr double kTargetCores = 2;
constexpr double kStreamFps = 25;

struct BenchOptions {
  int decode_threads = 2;             // threads decoding at once
  int decode_frames = 750;            // per thread and run (the video has 750)
  int decode_runs = 3;                // median of these
  std::vector<int> streams = {2, 8};  // cameras at pace=fast, one server each
  double warmup_s = 5;                // after every camera streams, before measuring
  double window_s = 10;               // one throughput window
  int windows = 3;                    // median of these
  int latency_cameras = 8;            // paced at the file's 25 fps
  double latency_s = 20;
  int fanout_cameras = 2;    // fewer than 8: leaves the CPU to the fan-out
  int fanout_clients = 500;  // reading
  int slow_clients = 50;     // never reading, 4 KiB receive buffer
  double fanout_s = 20;
  std::vector<std::string> only;  // sections to run (decode, service, latency, fanout); all
  // The cameras' detector: "default" (the motion model: colour, band and colour tests), "grey"
  // (the grey model with the band test, the fastest of the detection table in
  // docs/benchmarks.md), "hybrid" or "cnn" (the camera option detector, with the installed model).
  std::string detector = "default";

  json CameraOptions() const {
    if (detector == "grey") return {{"detector", "motion"}, {"grey", true}, {"shadow", "band"}};
    if (detector == "hybrid" || detector == "cnn") return {{"detector", detector}};
    return {{"detector", "motion"}};
  }
  // What the configuration column adds for the detector.
  std::string DetectorNote() const {
    if (detector == "default") return "";
    return detector == "grey" ? ", grey + band detector" : ", " + detector + " detector";
  }

  bool IsValid(std::string* error) const {
    auto fail = [error](const std::string& why) {
      *error = why;
      return false;
    };
    if (decode_threads < 1 || decode_frames < 10 || decode_runs < 1)
      return fail("decode_threads >= 1, decode_frames >= 10 and decode_runs >= 1");
    for (int n : streams) {
      if (n < 1 || n > 64) return fail("streams: each count from 1 to 64");
    }
    if (!(warmup_s >= 0) || !(window_s >= 1) || windows < 1)
      return fail("warmup >= 0 s, window >= 1 s and windows >= 1");
    if (latency_cameras < 1 || !(latency_s >= 1))
      return fail("latency_cameras >= 1, latency >= 1 s");
    if (fanout_cameras < 1 || fanout_clients < 1 || slow_clients < 0 || !(fanout_s >= 1))
      return fail("fanout_cameras >= 1, fanout_clients >= 1, slow_clients >= 0, fanout >= 1 s");
    for (const std::string& s : only) {
      if (s != "decode" && s != "service" && s != "latency" && s != "fanout")
        return fail("only: decode, service, latency or fanout, not '" + s + "'");
    }
    return true;
  }
  bool Runs(const std::string& section) const {
    return only.empty() || std::find(only.begin(), only.end(), section) != only.end();
  }
};

double Median(std::vector<double> v);
// The q-quantile by the nearest rank (q in [0, 1]).
double Quantile(std::vector<double> v, double q);
double Seconds(SteadyClock::duration d);
std::int64_t UnixNowMs();
// CPU time (user + system) of process `pid`, all its threads, in seconds; NAN when unreadable.
double ProcessCpuSeconds(pid_t pid);
double SelfCpuSeconds();
// Raises this process's open-file limit to its hard limit (the server, forked from here,
// inherits it). Returns the soft limit now in force.
rlim_t RaiseFileLimit();
// Bytes written by the server but not yet acknowledged by its peers, summed over its sockets on
// `port` (tx_queue of /proc/net/tcp): what stalled clients hold in the kernel.
double ServerSendQueueBytes(int port);
// Prometheus text as name{labels} -> value.
std::map<std::string, double> ParseMetrics(const std::string& text);

// ---------------------------------------------------------------------------------------------
// The stream: one simulated camera's video and its calibration.

struct Stream {
  std::string video;  // absolute path
  json calibration;   // cameras[0].calibration of site.json
  std::string codec;  // FourCC as read back
  int frames = 0;
  double fps = 0;
  cv::Size size;
};

std::optional<Stream> MakeStream(const std::string& dir, std::string* error);

// ---------------------------------------------------------------------------------------------
// The service, started fresh for each measurement.

class Service {
 public:
  static std::unique_ptr<Service> Start(const campos::testing::TempDir& dir,
                                        const std::string& name, std::string* error) {
    std::unique_ptr<Service> s(new Service());
    // Every client of the bench is on loopback, one address: no per-client rate limit.
    s->server_ = CamposServer::Start(dir.File(name + ".db"), {"--rate-limit", "0"}, {}, error);
    if (s->server_ == nullptr) return nullptr;
    s->pid_ = s->server_->pid();
    return s;
  }
  ~Service() {
    if (server_ != nullptr) server_->Stop();
  }

  int port() const { return server_->port(); }
  pid_t pid() const { return pid_; }
  std::string Log() const { return server_->Log(); }

  // Adds `n` cameras of `url`, each with `calibration`. Ids in ids().
  bool AddCameras(int n, const std::string& url, const json& calibration, const json& options,
                  std::string* error) {
    for (int i = 0; i < n; ++i) {
      HttpReply made =
          Http(port(), "POST", "/api/v1/cameras",
               json{{"name", "bench-" + std::to_string(i + 1)}, {"url", url}, {"options", options}}
                   .dump());
      if (made.status != 201) {
        *error = "POST /api/v1/cameras: " + std::to_string(made.status) + " " + made.body;
        return false;
      }
      const std::int64_t id = made.Json()["id"].get<std::int64_t>();
      HttpReply put = Http(port(), "PUT", "/api/v1/cameras/" + std::to_string(id) + "/calibration",
                           calibration.dump());
      if (put.status != 200 && put.status != 201) {
        *error = "PUT calibration: " + std::to_string(put.status) + " " + put.body;
        return false;
      }
      ids_.push_back(id);
    }
    return true;
  }

  std::vector<json> Statuses() const {
    std::vector<json> out;
    for (std::int64_t id : ids_) {
      HttpReply r = Http(port(), "GET", "/api/v1/cameras/" + std::to_string(id) + "/status");
      out.push_back(r.status == 200 ? r.Json() : json{{"state", "?"}, {"body", r.body}});
    }
    return out;
  }

  std::map<std::string, double> Metrics() const {
    return ParseMetrics(Http(port(), "GET", "/metrics").body);
  }

  // Waits until every camera streams, positions and has processed frames; false after `limit`.
  bool WaitStreaming(std::chrono::seconds limit, std::string* error) const {
    const auto deadline = SteadyClock::now() + limit;
    std::vector<json> st;
    while (SteadyClock::now() < deadline) {
      st = Statuses();
      const bool all = std::all_of(st.begin(), st.end(), [](const json& s) {
        return s.value("state", "") == "streaming" && s.value("positioning", false) &&
               s.value("frames_processed", 0L) > 0;
      });
      if (all) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    *error = "the cameras did not all stream and position within " + std::to_string(limit.count()) +
             " s; statuses:";
    for (const json& s : st) *error += "\n  " + s.dump();
    return false;
  }

  const std::vector<std::int64_t>& ids() const { return ids_; }

 private:
  Service() = default;
  std::unique_ptr<CamposServer> server_;
  pid_t pid_ = -1;
  std::vector<std::int64_t> ids_;
};

inline void Sleep(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

// 4. Fan-out (service_bench_fanout.cpp): many reading WebSocket clients and slow ones.
struct FanOutFigures {
  int cameras = 0;
  int clients = 0, connected = 0, closed_fast = 0;
  int slow = 0, slow_connected = 0;
  double slow_disconnected = NAN;
  double p50_ms = NAN, p99_ms = NAN, max_ms = NAN;
  double messages_per_s = NAN;     // positions received by the reading clients
  double others_per_s = NAN;       // other messages received by the reading clients
  double stalled_kib = NAN;        // in the server's socket send buffers, per slow client
  double server_sent_per_s = NAN;  // campos_ws_messages_sent_total growth
  double coalesced = NAN;
  double cores_used = NAN;
  std::string first_error;
};
std::optional<FanOutFigures> FanOut(const campos::testing::TempDir& dir, const Stream& stream,
                                    const BenchOptions& o, std::string* error);

// ---------------------------------------------------------------------------------------------
// The table.

class Table {
 public:
  void Row(const std::string& section, const std::string& what, const std::string& setting,
           const std::string& figure, const std::string& target = "") {
    rows_.push_back({section, what, setting, figure, target});
  }
  void Print() const {
    std::printf("| # | measurement | configuration | figure | target |\n|---|---|---|---|---|\n");
    for (const auto& r : rows_) {
      std::printf("| %s | %s | %s | %s | %s |\n", r[0].c_str(), r[1].c_str(), r[2].c_str(),
                  r[3].c_str(), r[4].c_str());
    }
  }

 private:
  std::vector<std::array<std::string, 5>> rows_;
};

std::string Fmt(const char* format, double v);
std::string Verdict(bool met);

}  // namespace campos::bench
