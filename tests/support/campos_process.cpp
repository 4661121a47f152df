#include "tests/support/campos_process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <regex>

#include "tests/support/test_paths.hpp"

extern char** environ;

namespace campos::testing {
namespace {

// fork + exec with stdout and stderr on a pipe. Returns the pid and the read end.
std::pair<pid_t, int> Spawn(const std::vector<std::string>& args,
                            const std::map<std::string, std::string>& env) {
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) return {-1, -1};
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    std::string entry = *e;
    // The test controls every CAMPOS_* variable.
    if (entry.rfind("CAMPOS_", 0) == 0) continue;
    env_strings.push_back(entry);
  }
  for (const auto& [k, v] : env) env_strings.push_back(k + "=" + v);
  std::vector<char*> argv;
  std::string binary = CamposBinary();
  argv.push_back(binary.data());
  std::vector<std::string> copy = args;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<char*> envp;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);

  pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    int devnull = open("/dev/null", O_RDONLY);
    dup2(devnull, 0);
    execve(binary.c_str(), argv.data(), envp.data());
    _exit(127);
  }
  close(fds[1]);
  return {pid, fds[0]};
}

int DecodeStatus(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

// Waits for `pid` up to `limit`, then kills it.
int WaitFor(pid_t pid, std::chrono::seconds limit) {
  auto deadline = std::chrono::steady_clock::now() + limit;
  int status = 0;
  while (true) {
    pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) return DecodeStatus(status);
    if (r < 0) return -1;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return DecodeStatus(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace

RunResult RunCampos(const std::vector<std::string>& args,
                    const std::map<std::string, std::string>& env, std::chrono::seconds limit) {
  RunResult result;
  auto [pid, fd] = Spawn(args, env);
  if (pid < 0) return result;
  std::thread reader([&result, fd = fd] {
    char buffer[4096];
    ssize_t n;
    while ((n = read(fd, buffer, sizeof buffer)) > 0)
      result.output.append(buffer, static_cast<std::size_t>(n));
    close(fd);
  });
  result.exit_code = WaitFor(pid, limit);
  reader.join();
  return result;
}

std::unique_ptr<CamposServer> CamposServer::Start(const std::string& db_path,
                                                  const std::vector<std::string>& extra,
                                                  const std::map<std::string, std::string>& env,
                                                  std::string* failure) {
  std::vector<std::string> args = {"serve", "--listen", "127.0.0.1:0", "--db", db_path};
  args.insert(args.end(), extra.begin(), extra.end());
  std::unique_ptr<CamposServer> server(new CamposServer());
  auto [pid, fd] = Spawn(args, env);
  if (pid < 0) {
    if (failure) *failure = "cannot start " + CamposBinary();
    return nullptr;
  }
  server->pid_ = pid;
  server->reader_ = std::thread([s = server.get(), fd = fd] { s->ReadLoop(fd); });

  static const std::regex kListening(R"re("event":"listening".*"port":([0-9]+))re");
  std::string port;  // stays empty when the server does not listen
  {
    MutexLock lock(&server->mutex_);
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    std::smatch match;
    bool found = false;
    bool timed_out = false;
    while (!(found = std::regex_search(server->log_, match, kListening)) && !server->eof_ &&
           !timed_out) {
      timed_out = !server->changed_.WaitUntil(lock, deadline);
    }
    if (found && !server->eof_) {
      port = match[1].str();
    } else if (failure) {
      *failure = "campos did not start listening; its log:\n" + server->log_;
    }
  }
  if (port.empty()) {
    server->Stop(SIGKILL);
    return nullptr;
  }
  server->port_ = std::stoi(port);
  return server;
}

void CamposServer::ReadLoop(int fd) {
  char buffer[4096];
  ssize_t n;
  while ((n = read(fd, buffer, sizeof buffer)) > 0) {
    MutexLock lock(&mutex_);
    log_.append(buffer, static_cast<std::size_t>(n));
    changed_.NotifyAll();
  }
  close(fd);
  MutexLock lock(&mutex_);
  eof_ = true;
  changed_.NotifyAll();
}

std::string CamposServer::Log() const {
  MutexLock lock(&mutex_);
  return log_;
}

bool CamposServer::WaitForLog(const std::string& text, std::chrono::seconds limit) {
  MutexLock lock(&mutex_);
  auto deadline = std::chrono::steady_clock::now() + limit;
  bool timed_out = false;
  while (log_.find(text) == std::string::npos && !eof_ && !timed_out) {
    timed_out = !changed_.WaitUntil(lock, deadline);
  }
  return log_.find(text) != std::string::npos;
}

int CamposServer::Stop(int signal, std::chrono::seconds limit) {
  if (pid_ > 0) {
    kill(pid_, signal);
    exit_code_ = WaitFor(pid_, limit);
    pid_ = -1;
  }
  if (reader_.joinable()) reader_.join();
  return exit_code_;
}

CamposServer::~CamposServer() { Stop(SIGKILL); }

}  // namespace campos::testing
