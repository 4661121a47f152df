// Fault campaign (issue 11, "Faults: streams"): a camera's RTSP server is killed (SIGKILL) and
// started again, over and over, under a running `campos serve`. Each cycle:
//   kill the server; wait until the camera reports it (state no longer "streaming");
//   leave it down for an outage (cycling through outage_ms, so short and long outages alike);
//   start it again on the same port; time until the camera is "streaming" with new frames.
// Over the campaign it samples the server's threads, open file descriptors and resident memory
// (/proc/PID) and prints, as one markdown table: the reconnect times (p50, p95, max, how many
// over 5 s), the detection times, and the resources at the start, after 10 cycles and at the
// end. Exit 1 when a cycle fails (no reconnect within 60 s), so that scripts can use it.
//   fault_rtsp [cycles=100] [outage_ms=500,2000,6000]
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/support/campos_process.hpp"
#include "tests/support/http_client.hpp"
#include "tests/support/rtsp_fixture.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using campos::testing::CamposServer;
using campos::testing::Http;
using campos::testing::HttpReply;
using campos::testing::RtspServer;
using campos::testing::TempDir;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

struct Resources {
  long threads = 0, fds = 0, rss_kib = 0;
};

Resources Sample(pid_t pid) {
  Resources r;
  const std::string proc = "/proc/" + std::to_string(pid);
  std::ifstream status(proc + "/status");
  for (std::string line; std::getline(status, line);) {
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (key == "Threads:") in >> r.threads;
    if (key == "VmRSS:") in >> r.rss_kib;
  }
  std::error_code ec;
  for (auto it = std::filesystem::directory_iterator(proc + "/fd", ec);
       !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
    ++r.fds;
  }
  return r;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  auto i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

json Status(int port, std::int64_t id) {
  HttpReply r = Http(port, "GET", "/api/v1/cameras/" + std::to_string(id) + "/status");
  return r.status == 200 ? r.Json() : json{{"state", "?"}, {"frames_in", -1}};
}

// Polls until `done(status)`; the elapsed seconds, or -1 after `limit`.
template <typename Done>
double WaitStatus(int port, std::int64_t id, Done done, std::chrono::seconds limit) {
  const auto start = Clock::now();
  while (Clock::now() - start < limit) {
    if (done(Status(port, id))) return std::chrono::duration<double>(Clock::now() - start).count();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return -1;
}

std::vector<int> ParseList(const std::string& text) {
  std::vector<int> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) out.push_back(std::stoi(item));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int cycles = 100;
  std::vector<int> outages_ms = {500, 2000, 6000};
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("cycles=", 0) == 0) {
      cycles = std::stoi(a.substr(7));
    } else if (a.rfind("outage_ms=", 0) == 0) {
      outages_ms = ParseList(a.substr(10));
    } else {
      std::fprintf(stderr, "usage: fault_rtsp [cycles=100] [outage_ms=500,2000,6000]\n");
      return 2;
    }
  }
  if (cycles < 1 || outages_ms.empty()) return 2;

  TempDir dir;
  const std::string sim = dir.File("sim");
  auto made = campos::testing::RunCampos({"simulate", "--out", sim, "--cameras", "1", "--targets",
                                          "4", "--seconds", "30", "--fps", "10", "--size",
                                          "640x480", "--seed", "5"});
  if (made.exit_code != 0) {
    std::fprintf(stderr, "fault_rtsp: campos simulate failed:\n%s\n", made.output.c_str());
    return 1;
  }
  json site = json::parse(std::ifstream(sim + "/site.json"));
  const std::string video = sim + "/" + site["cameras"][0]["video"].get<std::string>();
  std::string failure;
  auto rtsp = RtspServer::Start("cam", video, &failure);
  if (rtsp == nullptr) {
    std::fprintf(stderr, "fault_rtsp: %s\n", failure.c_str());
    return 1;
  }
  auto server = CamposServer::Start(dir.File("campos.db"), {"--workers", "1", "--rate-limit", "0"},
                                    {}, &failure);
  if (server == nullptr) {
    std::fprintf(stderr, "fault_rtsp: %s\n", failure.c_str());
    return 1;
  }
  const int port = server->port();
  HttpReply created = Http(port, "POST", "/api/v1/cameras",
                           json{{"name", "rtsp-cam"}, {"url", rtsp->url()}}.dump());
  if (created.status != 201) {
    std::fprintf(stderr, "fault_rtsp: POST camera: %s\n", created.body.c_str());
    return 1;
  }
  const std::int64_t id = created.Json()["id"].get<std::int64_t>();
  auto streaming = [](const json& s) { return s["state"] == "streaming"; };
  if (WaitStatus(port, id, streaming, std::chrono::seconds(60)) < 0) {
    std::fprintf(stderr, "fault_rtsp: the camera never streamed\n%s\n", server->Log().c_str());
    return 1;
  }
  std::this_thread::sleep_for(std::chrono::seconds(3));  // warmed up: pipeline, buffers
  const Resources start = Sample(server->pid());
  Resources after10 = start;

  std::vector<double> reconnect_s, detect_s;
  int failed = 0;
  for (int c = 0; c < cycles; ++c) {
    rtsp->Kill();
    double detect = WaitStatus(
        port, id, [](const json& s) { return s["state"] != "streaming"; },
        std::chrono::seconds(60));
    if (detect < 0) {
      std::fprintf(stderr, "cycle %d: the camera did not notice its server died\n", c + 1);
      ++failed;
      break;
    }
    detect_s.push_back(detect);
    std::this_thread::sleep_for(
        std::chrono::milliseconds(outages_ms[static_cast<std::size_t>(c) % outages_ms.size()]));
    const long frames_before = Status(port, id).value("frames_in", 0L);
    if (!rtsp->Restart(&failure)) {
      std::fprintf(stderr, "cycle %d: cannot restart the RTSP server: %s\n", c + 1,
                   failure.c_str());
      ++failed;
      break;
    }
    double back = WaitStatus(
        port, id,
        [&](const json& s) { return streaming(s) && s.value("frames_in", 0L) > frames_before; },
        std::chrono::seconds(60));
    if (back < 0) {
      std::fprintf(stderr, "cycle %d: no reconnect within 60 s\n", c + 1);
      ++failed;
      break;
    }
    reconnect_s.push_back(back);
    if (c + 1 == 10) after10 = Sample(server->pid());
    std::fprintf(stderr,
                 "cycle %d: outage %d ms, noticed in %.2f s, streaming again %.2f s after "
                 "the server's return\n",
                 c + 1, outages_ms[static_cast<std::size_t>(c) % outages_ms.size()], detect, back);
  }
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const Resources end = Sample(server->pid());
  const long reconnects = Status(port, id).value("reconnects", -1L);
  server->Stop();

  const auto over5 =
      std::count_if(reconnect_s.begin(), reconnect_s.end(), [](double s) { return s > 5; });
  std::printf("| measurement | figure |\n|---|---|\n");
  std::printf(
      "| cycles (kill -9 of the RTSP server, outage, restart) | %zu of %d; outages %s ms in turn "
      "|\n",
      reconnect_s.size(), cycles,
      [&] {
        std::string s;
        for (int o : outages_ms) s += (s.empty() ? "" : ", ") + std::to_string(o);
        return s;
      }()
          .c_str());
  std::printf(
      "| server's return to streaming again, p50 / p95 / max (s) | %.2f / %.2f / **%.2f** |\n",
      Percentile(reconnect_s, 0.5), Percentile(reconnect_s, 0.95), Percentile(reconnect_s, 1.0));
  std::printf("| cycles over 5 s | **%ld** |\n", static_cast<long>(over5));
  std::printf("| kill to the camera's state change, p50 / max (s) | %.2f / %.2f |\n",
              Percentile(detect_s, 0.5), Percentile(detect_s, 1.0));
  std::printf("| the camera's reconnects counter | %ld |\n", reconnects);
  std::printf("| threads: start / after 10 / end | %ld / %ld / %ld |\n", start.threads,
              after10.threads, end.threads);
  std::printf("| open fds: start / after 10 / end | %ld / %ld / %ld |\n", start.fds, after10.fds,
              end.fds);
  std::printf("| RSS MiB: start / after 10 / end | %.1f / %.1f / %.1f |\n", start.rss_kib / 1024.0,
              after10.rss_kib / 1024.0, end.rss_kib / 1024.0);
  return failed == 0 ? 0 : 1;
}
