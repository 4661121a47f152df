// The transport's tests run the real HttpServer on 127.0.0.1 (any free port, two io threads, no
// signal handling) with its Run() on a thread of its own; this owns that server and that thread.
// Used from the test's thread only.
#pragma once

#include <chrono>
#include <future>
#include <memory>
#include <utility>

#include "engine/status.hpp"
#include "server/http/http_server.hpp"
#include "server/log.hpp"

namespace campos::server {

class LoopbackServer {
 public:
  // Creates the server (`options`' host, port, threads and handle_signals are set here) and starts
  // its Run(). The error when it cannot listen.
  engine::Status Start(HttpServerOptions options, RequestHandler handler, const Logger* logger) {
    options.host = "127.0.0.1";
    options.port = 0;
    options.threads = 2;
    options.handle_signals = false;
    auto server = HttpServer::Create(options, std::move(handler), logger);
    if (!server.ok()) return server.status();
    server_ = std::move(server).value();
    done_ = std::async(std::launch::async, [server = server_.get()] { server->Run(); });
    return engine::Status::Ok();
  }

  // Stops the server; true when its Run() returned within a minute. The server stays, for its
  // Stats(), until Reset().
  bool Stop() {
    server_->Stop();
    return done_.wait_for(std::chrono::seconds(60)) == std::future_status::ready;
  }
  void Reset() { server_.reset(); }

  // Started and not Reset.
  bool running() const { return server_ != nullptr; }
  HttpServer* operator->() const { return server_.get(); }

 private:
  std::unique_ptr<HttpServer> server_;
  std::future<void> done_;  // destroyed first: waits for Run() to return
};

}  // namespace campos::server
