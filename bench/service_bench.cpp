#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

// The live service end to end, against decoding alone measured in the same run (issue 8,
// "Benchmarks"). One simulated 768x576 25 fps H.264 video (`campos simulate`, 6 targets) is the
// stream of every camera, with its true calibration, so the service really detects, tracks,
// positions and fuses. Four measurements, one markdown table:
//   1. decoding alone: cv::VideoCapture (CAP_FFMPEG, BGR, its default options, as the service
//      opens files) on T threads as fast as possible: frames per CPU-second of this process
//      and frames/s wall, median of repeated runs;
//   2. the whole service: N cameras of the video at pace=fast; over repeated windows the growth
//      of frames_processed, the server's CPU time (/proc/PID/stat) per stream, frames per
//      CPU-second and its ratio to decoding alone; medians of the windows;
//   3. latency: cameras paced at 25 fps and one WebSocket client: receive wall time minus the
//      message's latest_capture, p50 and p99, and the cameras' own latency_ms;
//   4. fan-out: many reading clients (one asynchronous Beast client here, on one thread) plus
//      slow clients with a small receive buffer that never read: receive time minus the
//      message's time, messages per second delivered, slow clients the server disconnected.
// Speed depends on the machine and its load: read the ratio, not the absolute figures.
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

namespace {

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
  // The cameras' detector: "default" (colour + band and colour tests) or "grey" (the grey model
  // with the band test, the fastest of the detection table in docs/benchmarks.md).
  std::string detector = "default";

  json CameraOptions() const {
    if (detector == "grey") return {{"grey", true}, {"shadow", "band"}};
    return json::object();
  }
  // What the configuration column adds for the detector.
  std::string DetectorNote() const { return detector == "grey" ? ", grey + band detector" : ""; }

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

const char* Usage() {
  return "usage: service_bench [quick] [key=value ...]\n"
         "  quick                 a short configuration for development\n"
         "  decode_threads=2 decode_frames=750 decode_runs=3\n"
         "  streams=2,8 warmup=5 window=10 windows=3\n"
         "  latency_cameras=8 latency=20\n"
         "  fanout_cameras=2 fanout_clients=500 slow_clients=50 fanout=20\n"
         "  only=decode,service,latency,fanout\n"
         "  detector=default|grey  the cameras' detector (grey: the grey model + band test)\n";
}

std::vector<std::string> Split(const std::string& text, char sep) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, sep)) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// Parses the command line into `o`; false with the reason in `error`.
bool ParseArgs(int argc, char** argv, BenchOptions* o, std::string* error) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "quick") {
      o->decode_frames = 200;
      o->decode_runs = 1;
      o->streams = {2};
      o->warmup_s = 2;
      o->window_s = 3;
      o->windows = 1;
      o->latency_cameras = 2;
      o->latency_s = 5;
      o->fanout_clients = 50;
      o->slow_clients = 5;
      o->fanout_s = 5;
      continue;
    }
    const std::size_t eq = arg.find('=');
    if (eq == std::string::npos) {
      *error = "unknown argument '" + arg + "'";
      return false;
    }
    const std::string key = arg.substr(0, eq);
    const std::string value = arg.substr(eq + 1);
    auto number = [&](auto* out) {
      auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), *out);
      if (ec != std::errc() || end != value.data() + value.size()) {
        *error = key + ": '" + value + "' is not a number";
        return false;
      }
      return true;
    };
    bool ok = true;
    if (key == "decode_threads")
      ok = number(&o->decode_threads);
    else if (key == "decode_frames")
      ok = number(&o->decode_frames);
    else if (key == "decode_runs")
      ok = number(&o->decode_runs);
    else if (key == "warmup")
      ok = number(&o->warmup_s);
    else if (key == "window")
      ok = number(&o->window_s);
    else if (key == "windows")
      ok = number(&o->windows);
    else if (key == "latency_cameras")
      ok = number(&o->latency_cameras);
    else if (key == "latency")
      ok = number(&o->latency_s);
    else if (key == "fanout_cameras")
      ok = number(&o->fanout_cameras);
    else if (key == "fanout_clients")
      ok = number(&o->fanout_clients);
    else if (key == "slow_clients")
      ok = number(&o->slow_clients);
    else if (key == "fanout")
      ok = number(&o->fanout_s);
    else if (key == "only")
      o->only = Split(value, ',');
    else if (key == "detector") {
      if (value != "default" && value != "grey") {
        *error = "detector: 'default' or 'grey', not '" + value + "'";
        return false;
      }
      o->detector = value;
    } else if (key == "streams") {
      o->streams.clear();
      for (const std::string& s : Split(value, ',')) {
        int n = 0;
        auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), n);
        if (ec != std::errc() || end != s.data() + s.size()) {
          *error = "streams: '" + s + "' is not a number";
          return false;
        }
        o->streams.push_back(n);
      }
    } else {
      *error = "unknown key '" + key + "'";
      return false;
    }
    if (!ok) return false;
  }
  return o->IsValid(error);
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

// The q-quantile by the nearest rank (q in [0, 1]).
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

double Seconds(SteadyClock::duration d) { return std::chrono::duration<double>(d).count(); }

std::int64_t UnixNowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// CPU time (user + system) of process `pid`, all its threads, in seconds; NAN when unreadable.
double ProcessCpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t paren = stat.rfind(')');
  if (paren == std::string::npos) return NAN;
  std::istringstream fields(stat.substr(paren + 2));
  std::vector<std::string> f;
  std::string s;
  while (fields >> s) f.push_back(s);
  // After the command: state (field 3) ... utime (14) and stime (15), in clock ticks.
  if (f.size() < 13) return NAN;
  const double ticks = static_cast<double>(sysconf(_SC_CLK_TCK));
  return (std::stod(f[11]) + std::stod(f[12])) / ticks;
}

double SelfCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  auto s = [](const timeval& t) { return static_cast<double>(t.tv_sec) + t.tv_usec / 1e6; };
  return s(u.ru_utime) + s(u.ru_stime);
}

// Raises this process's open-file limit to its hard limit (the server, forked from here,
// inherits it). Returns the soft limit now in force.
rlim_t RaiseFileLimit() {
  rlimit r{};
  getrlimit(RLIMIT_NOFILE, &r);
  r.rlim_cur = r.rlim_max;
  setrlimit(RLIMIT_NOFILE, &r);
  getrlimit(RLIMIT_NOFILE, &r);
  return r.rlim_cur;
}

// Bytes written by the server but not yet acknowledged by its peers, summed over its sockets on
// `port` (tx_queue of /proc/net/tcp): what stalled clients hold in the kernel.
double ServerSendQueueBytes(int port) {
  std::ifstream in("/proc/net/tcp");
  std::string line;
  std::getline(in, line);  // header
  double total = 0;
  while (std::getline(in, line)) {
    // "  sl  local_address rem_address   st tx_queue:rx_queue ..." (addresses and queues in hex)
    std::istringstream fields(line);
    std::string slot, local, remote, state, queues;
    if (!(fields >> slot >> local >> remote >> state >> queues)) continue;
    const std::size_t colon = local.find(':');
    if (colon == std::string::npos || std::stoi(local.substr(colon + 1), nullptr, 16) != port)
      continue;
    total += static_cast<double>(std::stoul(queues.substr(0, queues.find(':')), nullptr, 16));
  }
  return total;
}

// Prometheus text as name{labels} -> value.
std::map<std::string, double> ParseMetrics(const std::string& text) {
  std::map<std::string, double> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::size_t space = line.rfind(' ');
    if (space == std::string::npos) continue;
    try {
      out[line.substr(0, space)] = std::stod(line.substr(space + 1));
    } catch (const std::exception&) {
    }
  }
  return out;
}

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

std::optional<Stream> MakeStream(const std::string& dir, std::string* error) {
  auto made = campos::testing::RunCampos(
      {"simulate", "--out", dir, "--cameras", "1", "--targets", "6", "--seconds", "30", "--fps",
       "25", "--size", "768x576", "--seed", "3"},
      {}, std::chrono::seconds(600));
  if (made.exit_code != 0) {
    *error = "campos simulate failed (" + std::to_string(made.exit_code) + "):\n" + made.output;
    return std::nullopt;
  }
  Stream s;
  try {
    json site = json::parse(std::ifstream(dir + "/site.json"));
    s.video = dir + "/" + site["cameras"][0]["video"].get<std::string>();
    s.calibration = site["cameras"][0]["calibration"];
  } catch (const std::exception& e) {
    *error = "cannot read " + dir + "/site.json: " + e.what();
    return std::nullopt;
  }
  cv::VideoCapture cap(s.video, cv::CAP_FFMPEG);
  if (!cap.isOpened()) {
    *error = "OpenCV's FFmpeg backend cannot open " + s.video;
    return std::nullopt;
  }
  const int fourcc = static_cast<int>(cap.get(cv::CAP_PROP_FOURCC));
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    if (c > ' ') s.codec += c;
  }
  s.frames = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_COUNT));
  s.fps = cap.get(cv::CAP_PROP_FPS);
  s.size = {static_cast<int>(cap.get(cv::CAP_PROP_FRAME_WIDTH)),
            static_cast<int>(cap.get(cv::CAP_PROP_FRAME_HEIGHT))};
  return s;
}

// ---------------------------------------------------------------------------------------------
// 1. Decoding alone.

struct DecodeFigures {
  double frames_per_cpu_s = NAN;
  double frames_per_s = NAN;
  long frames = 0;  // per run, all threads
  bool ok = false;
};

// `threads` threads each decode `frames` frames of `video` (reopened at its end) to BGR.
DecodeFigures DecodeOnce(const std::string& video, int threads, int frames) {
  std::vector<long> decoded(static_cast<std::size_t>(threads), 0);
  const double cpu0 = SelfCpuSeconds();
  const auto t0 = SteadyClock::now();
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      cv::VideoCapture cap;
      cv::Mat bgr;
      long n = 0;
      while (n < frames) {
        if (!cap.isOpened() && !cap.open(video, cv::CAP_FFMPEG)) break;
        if (!cap.read(bgr) || bgr.empty()) {
          cap.release();
          continue;
        }
        ++n;
      }
      decoded[static_cast<std::size_t>(t)] = n;
    });
  }
  for (auto& th : pool) th.join();
  const double wall = Seconds(SteadyClock::now() - t0);
  const double cpu = SelfCpuSeconds() - cpu0;
  DecodeFigures f;
  for (long n : decoded) f.frames += n;
  f.ok = f.frames == static_cast<long>(threads) * frames;
  f.frames_per_cpu_s = static_cast<double>(f.frames) / cpu;
  f.frames_per_s = static_cast<double>(f.frames) / wall;
  return f;
}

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

void Sleep(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

// ---------------------------------------------------------------------------------------------
// 2. Throughput.

struct Sample {
  SteadyClock::time_point at;
  double cpu_s = 0;
  double processed = 0;
  double in = 0;
  double dropped = 0;
  std::vector<double> processing_ms;
};

Sample Take(const Service& service) {
  Sample s;
  s.at = SteadyClock::now();
  s.cpu_s = ProcessCpuSeconds(service.pid());
  for (const json& st : service.Statuses()) {
    s.processed += st.value("frames_processed", 0.0);
    s.in += st.value("frames_in", 0.0);
    s.dropped += st.value("frames_dropped", 0.0);
    s.processing_ms.push_back(st.value("processing_ms", NAN));
  }
  return s;
}

struct ThroughputFigures {
  int cameras = 0;
  double processed_per_s = NAN;  // medians over the windows
  double in_per_s = NAN;
  double dropped_share = NAN;  // of the frames read
  double cores_used = NAN;     // CPU-seconds per second, whole server
  double frames_per_cpu_s = NAN;
  double processing_ms = NAN;  // median of the cameras' medians, last window
};

std::optional<ThroughputFigures> Throughput(const campos::testing::TempDir& dir,
                                            const Stream& stream, int cameras,
                                            const BenchOptions& o, std::string* error) {
  auto service = Service::Start(dir, "throughput-" + std::to_string(cameras), error);
  if (service == nullptr) return std::nullopt;
  if (!service->AddCameras(cameras, "file://" + stream.video + "?loop=1&pace=fast",
                           stream.calibration, o.CameraOptions(), error) ||
      !service->WaitStreaming(std::chrono::seconds(120), error)) {
    return std::nullopt;
  }
  Sleep(o.warmup_s);
  std::vector<double> processed, in, dropped, cores, per_cpu;
  Sample a = Take(*service);
  Sample b;
  for (int w = 0; w < o.windows; ++w) {
    Sleep(o.window_s);
    b = Take(*service);
    const double dt = Seconds(b.at - a.at);
    const double cpu = b.cpu_s - a.cpu_s;
    processed.push_back((b.processed - a.processed) / dt);
    in.push_back((b.in - a.in) / dt);
    dropped.push_back(b.in > a.in ? (b.dropped - a.dropped) / (b.in - a.in) : NAN);
    cores.push_back(cpu / dt);
    per_cpu.push_back((b.processed - a.processed) / cpu);
    a = b;
  }
  ThroughputFigures f;
  f.cameras = cameras;
  f.processed_per_s = Median(processed);
  f.in_per_s = Median(in);
  f.dropped_share = Median(dropped);
  f.cores_used = Median(cores);
  f.frames_per_cpu_s = Median(per_cpu);
  f.processing_ms = Median(b.processing_ms);
  return f;
}

// ---------------------------------------------------------------------------------------------
// 3. Latency with one client.

struct LatencyFigures {
  int cameras = 0;
  long messages = 0;
  long with_targets = 0;
  double p50_ms = NAN, p99_ms = NAN, max_ms = NAN;
  double status_latency_ms = NAN;                   // median over the cameras of their latency_ms
  double server_p50_ms = NAN, server_p99_ms = NAN;  // campos_stream_latency_ms
  double processed_per_s = NAN;
  double dropped_share = NAN;
  double cores_used = NAN;
};

std::optional<LatencyFigures> Latency(const campos::testing::TempDir& dir, const Stream& stream,
                                      const BenchOptions& o, std::string* error) {
  auto service = Service::Start(dir, "latency", error);
  if (service == nullptr) return std::nullopt;
  if (!service->AddCameras(o.latency_cameras, "file://" + stream.video + "?loop=1",
                           stream.calibration, o.CameraOptions(), error) ||
      !service->WaitStreaming(std::chrono::seconds(120), error)) {
    return std::nullopt;
  }
  Sleep(o.warmup_s);
  campos::testing::WsClient ws(service->port(), "/api/v1/stream");
  if (!ws.connected()) {
    *error = "WebSocket: " + ws.error();
    return std::nullopt;
  }
  LatencyFigures f;
  f.cameras = o.latency_cameras;
  std::vector<double> latency;
  const Sample a = Take(*service);
  const auto end = SteadyClock::now() + std::chrono::duration<double>(o.latency_s);
  while (SteadyClock::now() < end && !ws.closed()) {
    auto text = ws.Read(std::chrono::milliseconds(500));
    if (!text) continue;
    const std::int64_t received = UnixNowMs();
    json m = json::parse(*text, nullptr, false);
    if (m.is_discarded() || m.value("type", "") != "positions") continue;
    const std::int64_t capture = m.value("latest_capture", std::int64_t{0});
    ++f.messages;
    if (!m["targets"].empty()) ++f.with_targets;
    if (capture > 0) latency.push_back(static_cast<double>(received - capture));
  }
  const Sample b = Take(*service);
  const auto metrics = service->Metrics();
  ws.Close();
  if (latency.empty()) {
    *error = "no positions message with a capture time in " + std::to_string(o.latency_s) + " s";
    return std::nullopt;
  }
  f.p50_ms = Quantile(latency, 0.5);
  f.p99_ms = Quantile(latency, 0.99);
  f.max_ms = Quantile(latency, 1.0);
  std::vector<double> cam_latency;
  for (const json& st : service->Statuses()) cam_latency.push_back(st.value("latency_ms", NAN));
  f.status_latency_ms = Median(cam_latency);
  auto metric = [&](const std::string& key) {
    auto it = metrics.find(key);
    return it == metrics.end() ? NAN : it->second;
  };
  f.server_p50_ms = metric("campos_stream_latency_ms{quantile=\"0.5\"}");
  f.server_p99_ms = metric("campos_stream_latency_ms{quantile=\"0.99\"}");
  const double dt = Seconds(b.at - a.at);
  f.processed_per_s = (b.processed - a.processed) / dt;
  f.dropped_share = b.in > a.in ? (b.dropped - a.dropped) / (b.in - a.in) : NAN;
  f.cores_used = (b.cpu_s - a.cpu_s) / dt;
  return f;
}

// ---------------------------------------------------------------------------------------------
// 4. Fan-out: many reading clients on one io_context, on one thread.

// What the reading clients saw. Touched only on the io thread while it runs; read after it ends.
struct FanOutTally {
  int connected = 0;
  int failed = 0;
  int closed_by_server = 0;  // reading clients the server closed or reset while measuring
  std::string first_error;
  bool recording = false;
  long messages = 0;               // positions messages while recording
  long others = 0;                 // other messages (track_end, camera) while recording
  std::vector<double> latency_ms;  // receive time - message time
};

// One reading WebSocket client. Owned by the pool's vector; lives on the io thread.
class ReadingClient : public std::enable_shared_from_this<ReadingClient> {
 public:
  ReadingClient(net::io_context* ioc, FanOutTally* tally, std::function<void()> settled)
      : ws_(*ioc), tally_(tally), settled_(std::move(settled)) {}

  void Start(const tcp::endpoint& endpoint) {
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(30));
    beast::get_lowest_layer(ws_).async_connect(endpoint, [self = shared_from_this(),
                                                          endpoint](beast::error_code ec) {
      if (ec) return self->Fail(ec, "connect");
      beast::get_lowest_layer(self->ws_).expires_never();
      self->ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::client));
      self->ws_.async_handshake("127.0.0.1:" + std::to_string(endpoint.port()), "/api/v1/stream",
                                [self](beast::error_code hec) {
                                  if (hec) return self->Fail(hec, "handshake");
                                  ++self->tally_->connected;
                                  self->settled_();
                                  self->Read();
                                });
    });
  }

  void Close() {
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

 private:
  void Fail(beast::error_code ec, const char* what) {
    ++tally_->failed;
    if (tally_->first_error.empty()) tally_->first_error = std::string(what) + ": " + ec.message();
    settled_();
  }

  void Read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      self->OnRead(ec);
    });
  }

  void OnRead(beast::error_code ec) {
    if (ec) {
      if (tally_->recording) ++tally_->closed_by_server;
      return;
    }
    const std::int64_t received = UnixNowMs();
    if (tally_->recording) {
      // The messages start {"type":"positions","time":N,...}: a scan, not a parse, keeps this
      // client's own cost out of the latency.
      const auto data = buffer_.cdata();
      const std::string_view text(static_cast<const char*>(data.data()), data.size());
      if (text.substr(0, 40).find("\"positions\"") != std::string_view::npos) {
        const std::size_t at = text.find("\"time\":");
        std::int64_t time_ms = 0;
        if (at != std::string_view::npos) {
          const char* begin = text.data() + at + 7;
          std::from_chars(begin, text.data() + text.size(), time_ms);
        }
        ++tally_->messages;
        if (time_ms > 0) tally_->latency_ms.push_back(static_cast<double>(received - time_ms));
      } else {
        ++tally_->others;
      }
    }
    buffer_.consume(buffer_.size());
    Read();
  }

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  FanOutTally* tally_;
  std::function<void()> settled_;
};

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
                                    const BenchOptions& o, std::string* error) {
  auto service = Service::Start(dir, "fanout", error);
  if (service == nullptr) return std::nullopt;
  if (!service->AddCameras(o.fanout_cameras, "file://" + stream.video + "?loop=1",
                           stream.calibration, o.CameraOptions(), error) ||
      !service->WaitStreaming(std::chrono::seconds(120), error)) {
    return std::nullopt;
  }
  FanOutFigures f;
  f.cameras = o.fanout_cameras;
  f.clients = o.fanout_clients;
  f.slow = o.slow_clients;

  // The slow ones first, so that they are behind by the time the measurement starts.
  campos::testing::WsClientOptions slow_options;
  slow_options.receive_buffer_bytes = 4096;
  std::vector<std::unique_ptr<campos::testing::WsClient>> slow;
  for (int i = 0; i < o.slow_clients; ++i) {
    slow.push_back(std::make_unique<campos::testing::WsClient>(service->port(), "/api/v1/stream",
                                                               slow_options));
    if (slow.back()->connected()) ++f.slow_connected;
  }

  net::io_context ioc;
  FanOutTally tally;
  std::vector<std::shared_ptr<ReadingClient>> clients;
  const tcp::endpoint endpoint(net::ip::address_v4::loopback(),
                               static_cast<unsigned short>(service->port()));
  // At most kInFlight handshakes at once, so that the listen backlog never overflows.
  constexpr int kInFlight = 32;
  int started = 0;
  std::function<void()> start_next = [&] {
    if (started >= o.fanout_clients) return;
    ++started;
    auto c = std::make_shared<ReadingClient>(&ioc, &tally, [&] { start_next(); });
    clients.push_back(c);
    c->Start(endpoint);
  };
  net::post(ioc, [&] {
    for (int i = 0; i < kInFlight; ++i) start_next();
  });
  auto guard = net::make_work_guard(ioc);
  std::thread io([&] { ioc.run(); });

  auto on_io = [&](auto fn) {  // runs fn on the io thread and waits for it
    std::promise<void> done;
    net::post(ioc, [&] {
      fn();
      done.set_value();
    });
    done.get_future().wait();
  };
  const auto connect_deadline = SteadyClock::now() + std::chrono::seconds(120);
  bool settled = false;
  while (!settled && SteadyClock::now() < connect_deadline) {
    on_io([&] { settled = tally.connected + tally.failed >= o.fanout_clients; });
    if (!settled) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  Sleep(std::min(o.warmup_s, 2.0));
  const auto m0 = service->Metrics();
  const double cpu0 = ProcessCpuSeconds(service->pid());
  const auto t0 = SteadyClock::now();
  on_io([&] { tally.recording = true; });
  Sleep(o.fanout_s);
  on_io([&] { tally.recording = false; });
  const double dt = Seconds(SteadyClock::now() - t0);
  const double cpu1 = ProcessCpuSeconds(service->pid());
  const auto m1 = service->Metrics();
  const double stalled_bytes = ServerSendQueueBytes(service->port());
  on_io([&] {
    for (auto& c : clients) c->Close();
  });
  guard.reset();
  ioc.stop();
  io.join();
  clients.clear();
  slow.clear();

  auto metric = [](const std::map<std::string, double>& m, const std::string& key) {
    auto it = m.find(key);
    return it == m.end() ? NAN : it->second;
  };
  f.connected = tally.connected;
  f.closed_fast = tally.closed_by_server;
  f.first_error = tally.first_error;
  f.p50_ms = Quantile(tally.latency_ms, 0.5);
  f.p99_ms = Quantile(tally.latency_ms, 0.99);
  f.max_ms = Quantile(tally.latency_ms, 1.0);
  f.messages_per_s = static_cast<double>(tally.messages) / dt;
  f.others_per_s = static_cast<double>(tally.others) / dt;
  if (f.slow_connected > 0) f.stalled_kib = stalled_bytes / 1024 / f.slow_connected;
  f.server_sent_per_s =
      (metric(m1, "campos_ws_messages_sent_total") - metric(m0, "campos_ws_messages_sent_total")) /
      dt;
  f.coalesced = metric(m1, "campos_ws_positions_coalesced_total");
  f.slow_disconnected = metric(m1, "campos_ws_slow_clients_disconnected_total");
  f.cores_used = (cpu1 - cpu0) / dt;
  if (tally.connected == 0) {
    *error = "no reading client connected: " + tally.first_error;
    return std::nullopt;
  }
  return f;
}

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

std::string Fmt(const char* format, double v) {
  if (std::isnan(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

std::string Verdict(bool met) { return met ? "met" : "missed"; }

}  // namespace

int main(int argc, char** argv) {
  BenchOptions o;
  std::string error;
  if (!ParseArgs(argc, argv, &o, &error)) {
    std::fprintf(stderr, "service_bench: %s\n%s", error.c_str(), Usage());
    return 2;
  }
  const rlim_t files = RaiseFileLimit();
  const rlim_t needed = static_cast<rlim_t>(o.fanout_clients + o.slow_clients) * 2 + 200;
  if (o.Runs("fanout") && files < needed) {
    std::fprintf(stderr,
                 "service_bench: the open-file limit is %llu, the fan-out needs about %llu; "
                 "raise the hard limit (ulimit -Hn) or lower fanout_clients\n",
                 static_cast<unsigned long long>(files), static_cast<unsigned long long>(needed));
    return 1;
  }
  campos::testing::TempDir dir;
  std::fprintf(stderr, "service_bench: simulating the stream...\n");
  auto stream = MakeStream(dir.File("sim"), &error);
  if (!stream) {
    std::fprintf(stderr, "service_bench: %s\n", error.c_str());
    return 1;
  }
  const std::string video = std::to_string(stream->size.width) + "x" +
                            std::to_string(stream->size.height) + " " + stream->codec + " " +
                            Fmt("%.0f", stream->fps) + " fps";
  Table table;
  int failures = 0;
  auto fail = [&](const std::string& section) {
    std::fprintf(stderr, "service_bench: %s: %s\n", section.c_str(), error.c_str());
    ++failures;
  };

  double decode_per_cpu = NAN;
  if (o.Runs("decode")) {
    std::fprintf(stderr, "service_bench: decoding alone...\n");
    std::vector<double> per_cpu, per_s;
    bool ok = true;
    for (int r = 0; r < o.decode_runs; ++r) {
      DecodeFigures d = DecodeOnce(stream->video, o.decode_threads, o.decode_frames);
      ok = ok && d.ok;
      per_cpu.push_back(d.frames_per_cpu_s);
      per_s.push_back(d.frames_per_s);
    }
    if (!ok) {
      error = "a decoding thread could not read its frames of " + stream->video;
      fail("decode");
    }
    decode_per_cpu = Median(per_cpu);
    const std::string setting = std::to_string(o.decode_threads) + " threads x " +
                                std::to_string(o.decode_frames) + " frames, " + video +
                                ", median of " + std::to_string(o.decode_runs);
    table.Row("1", "decode alone (FFmpeg to BGR): frames per CPU-second", setting,
              Fmt("%.0f", decode_per_cpu), "baseline");
    table.Row("1", "decode alone: frames/s wall", setting, Fmt("%.0f", Median(per_s)));
    table.Row("1", "decode alone: streams of 25 fps on 2 cores", setting,
              Fmt("%.1f", decode_per_cpu * kTargetCores / kStreamFps));
  }

  if (o.Runs("service")) {
    for (int n : o.streams) {
      std::fprintf(stderr, "service_bench: the service with %d cameras at pace=fast...\n", n);
      auto t = Throughput(dir, *stream, n, o, &error);
      if (!t) {
        fail("service " + std::to_string(n));
        continue;
      }
      const std::string setting = std::to_string(n) + " cameras, pace=fast, median of " +
                                  std::to_string(o.windows) + " x " + Fmt("%.0f", o.window_s) +
                                  " s" + o.DetectorNote();
      const double ratio = t->frames_per_cpu_s / decode_per_cpu;
      table.Row("2", "service: frames processed/s (all cameras)", setting,
                Fmt("%.0f", t->processed_per_s));
      table.Row("2", "service: frames read/s; share dropped", setting,
                Fmt("%.0f", t->in_per_s) + "; " + Fmt("%.0f%%", 100 * t->dropped_share));
      table.Row("2", "service: CPU per stream (cores); whole server", setting,
                Fmt("%.3f", t->cores_used / n) + "; " + Fmt("%.2f", t->cores_used));
      table.Row("2", "service: processing ms per frame (median of cameras)", setting,
                Fmt("%.2f", t->processing_ms));
      table.Row("2", "service: frames processed per CPU-second", setting,
                Fmt("%.0f", t->frames_per_cpu_s));
      // Where the CPU goes: every frame read is decoded, dropped or not; at the baseline's cost.
      const double cpu_ms = 1000 / t->frames_per_cpu_s;
      const double decode_ms = 1000 * t->in_per_s / decode_per_cpu / t->processed_per_s;
      table.Row("2", "service: CPU ms per processed frame; of which decoding frames read", setting,
                Fmt("%.2f", cpu_ms) + "; " + Fmt("%.2f", decode_ms));
      table.Row("2", "service / decode alone, per CPU-second", setting, Fmt("%.2fx", ratio),
                std::isnan(ratio) ? ">= 0.6x" : ">= 0.6x: " + Verdict(ratio >= 0.6));
      const double sustained = t->frames_per_cpu_s * kTargetCores / kStreamFps;
      table.Row("2", "service: streams of 25 fps that 2 cores sustain", setting,
                Fmt("%.1f", sustained), ">= 0.6x decode (about 32)");
    }
  }

  if (o.Runs("latency")) {
    std::fprintf(stderr, "service_bench: latency with %d paced cameras...\n", o.latency_cameras);
    auto l = Latency(dir, *stream, o, &error);
    if (!l) {
      fail("latency");
    } else {
      const std::string setting = std::to_string(l->cameras) + " cameras at " +
                                  Fmt("%.0f", stream->fps) + " fps, 1 client, " +
                                  Fmt("%.0f", o.latency_s) + " s, " + std::to_string(l->messages) +
                                  " positions messages (" + std::to_string(l->with_targets) +
                                  " with targets)" + o.DetectorNote();
      table.Row(
          "3", "capture to WebSocket receive, p50 / p99 / max ms", setting,
          Fmt("%.0f", l->p50_ms) + " / " + Fmt("%.0f", l->p99_ms) + " / " + Fmt("%.0f", l->max_ms),
          "p99 <= 50 ms: " + Verdict(l->p99_ms <= 50));
      table.Row("3", "cameras' latency_ms (capture to processed; median of cameras)", setting,
                Fmt("%.1f", l->status_latency_ms));
      table.Row("3", "server's campos_stream_latency_ms p50 / p99", setting,
                Fmt("%.0f", l->server_p50_ms) + " / " + Fmt("%.0f", l->server_p99_ms));
      const double per_cpu = l->processed_per_s / l->cores_used;
      table.Row("3", "paced: frames processed per CPU-second; ratio to decode alone", setting,
                Fmt("%.0f", per_cpu) + "; " + Fmt("%.2fx", per_cpu / decode_per_cpu));
      table.Row("3", "frames processed/s of offered; share dropped; server cores", setting,
                Fmt("%.0f", l->processed_per_s) + " of " + Fmt("%.0f", stream->fps * l->cameras) +
                    "; " + Fmt("%.0f%%", 100 * l->dropped_share) + "; " +
                    Fmt("%.2f", l->cores_used));
    }
  }

  if (o.Runs("fanout")) {
    std::fprintf(stderr, "service_bench: fan-out to %d + %d slow clients...\n", o.fanout_clients,
                 o.slow_clients);
    auto f = FanOut(dir, *stream, o, &error);
    if (!f) {
      fail("fanout");
    } else {
      const std::string setting =
          std::to_string(f->connected) + " of " + std::to_string(f->clients) + " reading + " +
          std::to_string(f->slow_connected) + " of " + std::to_string(f->slow) +
          " slow clients (4 KiB receive buffer, never read), " + std::to_string(f->cameras) +
          " cameras at 25 fps, 10 Hz, " + Fmt("%.0f", o.fanout_s) + " s";
      table.Row(
          "4", "fan-out: receive - message time, p50 / p99 / max ms", setting,
          Fmt("%.0f", f->p50_ms) + " / " + Fmt("%.0f", f->p99_ms) + " / " + Fmt("%.0f", f->max_ms),
          "p99 <= 100 ms: " + Verdict(f->p99_ms <= 100));
      table.Row("4", "fan-out: positions messages/s received by the reading clients", setting,
                Fmt("%.0f", f->messages_per_s), Fmt("%.0f", 10.0 * f->connected) + " (10 Hz each)");
      table.Row("4", "fan-out: other messages/s received (track_end, camera)", setting,
                Fmt("%.0f", f->others_per_s));
      table.Row("4", "fan-out: KiB per slow client in the server's socket send buffer, at the end",
                setting, Fmt("%.0f", f->stalled_kib));
      table.Row("4", "fan-out: messages/s the server wrote (campos_ws_messages_sent_total)",
                setting, Fmt("%.0f", f->server_sent_per_s));
      table.Row("4", "fan-out: slow clients disconnected; reading clients closed", setting,
                Fmt("%.0f", f->slow_disconnected) + " of " + std::to_string(f->slow_connected) +
                    "; " + std::to_string(f->closed_fast),
                "reading clients closed: 0");
      table.Row("4", "fan-out: server cores", setting, Fmt("%.2f", f->cores_used));
      if (!f->first_error.empty()) {
        std::fprintf(stderr, "service_bench: fan-out: first client error: %s\n",
                     f->first_error.c_str());
      }
    }
  }
  std::printf("\nmachine: %u cores; load average at the end: ",
              std::thread::hardware_concurrency());
  double load[3] = {NAN, NAN, NAN};
  if (getloadavg(load, 3) == 3) std::printf("%.1f %.1f %.1f", load[0], load[1], load[2]);
  std::printf("\n\n");
  table.Print();
  return failures == 0 ? 0 : 1;
}
