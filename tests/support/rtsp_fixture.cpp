#include "tests/support/rtsp_fixture.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string_view>
#include <thread>
#include <vector>

#include "tests/support/test_paths.hpp"

namespace campos::testing {
namespace {

using Clock = std::chrono::steady_clock;

// Waits for `pid` up to `limit`; true when it exited (and was reaped).
bool WaitExit(pid_t pid, std::chrono::milliseconds limit) {
  auto deadline = Clock::now() + limit;
  while (true) {
    int status = 0;
    pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid || r < 0) return true;
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace

std::unique_ptr<RtspServer> RtspServer::Start(const std::string& path, const std::string& file,
                                              std::string* failure,
                                              const std::string& credentials) {
  std::unique_ptr<RtspServer> server(new RtspServer(path, file, credentials));
  if (!server->Launch(0, failure)) return nullptr;
  return server;
}

RtspServer::~RtspServer() {
  if (pid_ > 0) {
    kill(pid_, SIGTERM);
    if (!WaitExit(pid_, std::chrono::seconds(10))) {
      kill(pid_, SIGKILL);
      WaitExit(pid_, std::chrono::seconds(10));
    }
  }
  if (stdout_fd_ >= 0) close(stdout_fd_);
}

std::string RtspServer::url() const {
  return "rtsp://127.0.0.1:" + std::to_string(port_) + "/" + path_;
}

void RtspServer::Kill() {
  if (pid_ <= 0) return;
  kill(pid_, SIGKILL);
  WaitExit(pid_, std::chrono::seconds(10));
  pid_ = -1;
  close(stdout_fd_);
  stdout_fd_ = -1;
}

bool RtspServer::Restart(std::string* failure) {
  Kill();
  auto deadline = Clock::now() + std::chrono::seconds(30);
  std::string why;
  while (Clock::now() < deadline) {
    if (Launch(port_, &why)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  if (failure)
    *failure = "cannot restart the RTSP server on port " + std::to_string(port_) + ": " + why;
  return false;
}

bool RtspServer::Launch(int port, std::string* failure) {
  auto fail = [failure](const std::string& message) {
    if (failure) *failure = message;
    return false;
  };
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) return fail("pipe failed");
  std::string binary = RtspServerBinary();
  std::vector<std::string> args = {binary, std::to_string(port), path_};
  if (!file_.empty()) args.push_back(file_);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // The environment, made before fork (the child may only exec).
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) {
    if (std::string_view(*e).starts_with("RTSP_AUTH=")) continue;
    env.emplace_back(*e);
  }
  if (!credentials_.empty()) env.push_back("RTSP_AUTH=" + credentials_);
  std::vector<char*> envp;
  for (auto& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);

  pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    return fail("fork failed");
  }
  if (pid == 0) {
    dup2(fds[1], 1);
    int devnull = open("/dev/null", O_RDONLY);
    dup2(devnull, 0);
    execve(binary.c_str(), argv.data(), envp.data());
    _exit(127);
  }
  close(fds[1]);

  // Its first line: "ready PORT".
  std::string out;
  auto deadline = Clock::now() + std::chrono::seconds(30);
  while (out.find('\n') == std::string::npos && Clock::now() < deadline) {
    pollfd p{fds[0], POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    char buffer[256];
    ssize_t n = read(fds[0], buffer, sizeof buffer);
    if (n <= 0) break;  // exited
    out.append(buffer, static_cast<std::size_t>(n));
  }
  int bound = 0;
  if (out.rfind("ready ", 0) == 0) bound = std::atoi(out.c_str() + 6);
  if (bound <= 0) {
    close(fds[0]);
    kill(pid, SIGKILL);
    WaitExit(pid, std::chrono::seconds(10));
    return fail("rtsp_server did not get ready (it printed '" + out + "')");
  }
  pid_ = pid;
  port_ = bound;
  stdout_fd_ = fds[0];
  return true;
}

}  // namespace campos::testing
