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
#include "bench/service_bench.hpp"

namespace {

using namespace campos::bench;  // NOLINT: the bench's own harness

const char* Usage() {
  return "usage: service_bench [quick] [key=value ...]\n"
         "  quick                 a short configuration for development\n"
         "  decode_threads=2 decode_frames=750 decode_runs=3\n"
         "  streams=2,8 warmup=5 window=10 windows=3\n"
         "  latency_cameras=8 latency=20\n"
         "  fanout_cameras=2 fanout_clients=500 slow_clients=50 fanout=20\n"
         "  only=decode,service,latency,fanout\n"
         "  detector=default|grey|hybrid|cnn  the cameras' detector (default: the motion model;\n"
         "                         grey: its grey model + band test)\n";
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
      if (value != "default" && value != "grey" && value != "hybrid" && value != "cnn") {
        *error = "detector: 'default', 'grey', 'hybrid' or 'cnn', not '" + value + "'";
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

// What each section's report needs: the stream, the options, the table, and the failures.
struct Run {
  const campos::testing::TempDir& dir;
  const Stream& stream;
  const BenchOptions& o;
  std::string video;  // "768x576 H264 25 fps"
  Table table;
  std::string error;
  int failures = 0;
  void Fail(const std::string& section) {
    std::fprintf(stderr, "service_bench: %s: %s\n", section.c_str(), error.c_str());
    ++failures;
  }
};

// 1. Decoding alone; its frames per CPU-second, the baseline of the others.
double ReportDecode(Run& run) {
  const BenchOptions& o = run.o;
  const Stream& stream = run.stream;
  Table& table = run.table;
  std::string& error = run.error;
  double decode_per_cpu = NAN;
  std::fprintf(stderr, "service_bench: decoding alone...\n");
  std::vector<double> per_cpu, per_s;
  bool ok = true;
  for (int r = 0; r < o.decode_runs; ++r) {
    DecodeFigures d = DecodeOnce(stream.video, o.decode_threads, o.decode_frames);
    ok = ok && d.ok;
    per_cpu.push_back(d.frames_per_cpu_s);
    per_s.push_back(d.frames_per_s);
  }
  if (!ok) {
    error = "a decoding thread could not read its frames of " + stream.video;
    run.Fail("decode");
  }
  decode_per_cpu = Median(per_cpu);
  const std::string setting = std::to_string(o.decode_threads) + " threads x " +
                              std::to_string(o.decode_frames) + " frames, " + run.video +
                              ", median of " + std::to_string(o.decode_runs);
  table.Row("1", "decode alone (FFmpeg to BGR): frames per CPU-second", setting,
            Fmt("%.0f", decode_per_cpu), "baseline");
  table.Row("1", "decode alone: frames/s wall", setting, Fmt("%.0f", Median(per_s)));
  table.Row("1", "decode alone: streams of 25 fps on 2 cores", setting,
            Fmt("%.1f", decode_per_cpu * kTargetCores / kStreamFps));
  return decode_per_cpu;
}

// 2. The service at pace=fast, for each count of cameras.
void ReportService(Run& run, double decode_per_cpu) {
  const BenchOptions& o = run.o;
  const Stream& stream = run.stream;
  Table& table = run.table;
  std::string& error = run.error;
  for (int n : o.streams) {
    std::fprintf(stderr, "service_bench: the service with %d cameras at pace=fast...\n", n);
    auto t = Throughput(run.dir, stream, n, o, &error);
    if (!t) {
      run.Fail("service " + std::to_string(n));
      continue;
    }
    const std::string setting = std::to_string(n) + " cameras, pace=fast, median of " +
                                std::to_string(o.windows) + " x " + Fmt("%.0f", o.window_s) + " s" +
                                o.DetectorNote();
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

// 3. Capture-to-WebSocket latency with paced cameras.
void ReportLatency(Run& run, double decode_per_cpu) {
  const BenchOptions& o = run.o;
  const Stream& stream = run.stream;
  Table& table = run.table;
  std::string& error = run.error;
  std::fprintf(stderr, "service_bench: latency with %d paced cameras...\n", o.latency_cameras);
  auto l = Latency(run.dir, stream, o, &error);
  if (!l) {
    run.Fail("latency");
  } else {
    const std::string setting =
        std::to_string(l->cameras) + " cameras at " + Fmt("%.0f", stream.fps) + " fps, 1 client, " +
        Fmt("%.0f", o.latency_s) + " s, " + std::to_string(l->messages) + " positions messages (" +
        std::to_string(l->with_targets) + " with targets)" + o.DetectorNote();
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
              Fmt("%.0f", l->processed_per_s) + " of " + Fmt("%.0f", stream.fps * l->cameras) +
                  "; " + Fmt("%.0f%%", 100 * l->dropped_share) + "; " + Fmt("%.2f", l->cores_used));
  }
}

// 4. The WebSocket fan-out.
void ReportFanOut(Run& run) {
  const BenchOptions& o = run.o;
  const Stream& stream = run.stream;
  Table& table = run.table;
  std::string& error = run.error;
  std::fprintf(stderr, "service_bench: fan-out to %d + %d slow clients...\n", o.fanout_clients,
               o.slow_clients);
  auto f = FanOut(run.dir, stream, o, &error);
  if (!f) {
    run.Fail("fanout");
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
    table.Row("4", "fan-out: messages/s the server wrote (campos_ws_messages_sent_total)", setting,
              Fmt("%.0f", f->server_sent_per_s));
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
  Run run{dir, *stream, o, video, {}, {}, 0};
  const double decode_per_cpu = o.Runs("decode") ? ReportDecode(run) : NAN;
  if (o.Runs("service")) ReportService(run, decode_per_cpu);
  if (o.Runs("latency")) ReportLatency(run, decode_per_cpu);
  if (o.Runs("fanout")) ReportFanOut(run);
  std::printf("\nmachine: %u cores; load average at the end: ",
              std::thread::hardware_concurrency());
  double load[3] = {NAN, NAN, NAN};
  if (getloadavg(load, 3) == 3) std::printf("%.1f %.1f %.1f", load[0], load[1], load[2]);
  std::printf("\n\n");
  run.table.Print();
  return run.failures == 0 ? 0 : 1;
}
