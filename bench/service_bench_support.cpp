// service_bench's shared helpers (bench/service_bench.hpp).
#include "bench/service_bench.hpp"

namespace campos::bench {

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

std::string Fmt(const char* format, double v) {
  if (std::isnan(v)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

std::string Verdict(bool met) { return met ? "met" : "missed"; }

}  // namespace campos::bench
