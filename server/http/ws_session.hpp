// The WebSocket session of /api/v1/stream, handed over by an HTTP session (http_session.hpp)
// that accepted the upgrade. Internal to server/http/http_server.cpp.
#pragma once

#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include "server/http/connection.hpp"

namespace campos::server::http_internal {

// The kernel send buffer of a WebSocket connection: some seconds of positions for a site.
constexpr int kStreamSendBufferBytes = 64 << 10;

// A WebSocket of /api/v1/stream: sends what the hub queues for its client, one message at a time,
// and reads the client's subscribe messages. Ends on a close (either side), an error, a ping
// that gets no answer, or the hub's request (too slow, shutting down). Over a PlainStream (ws://)
// or a TlsStream (wss://, whose close ends TLS too, within the same close timeout).
template <typename Stream>
class WsSession : public Connection, public std::enable_shared_from_this<WsSession<Stream>> {
 public:
  // `tls_context`: a TlsStream's context, kept as long as the stream (null for a PlainStream).
  WsSession(Stream&& stream, std::shared_ptr<Shared> shared, api::StreamFilter filter,
            std::string remote, http::request<http::string_body>&& request,
            std::shared_ptr<ssl::context> tls_context)
      : tls_context_(std::move(tls_context)),
        ws_(std::move(stream)),
        shared_(std::move(shared)),
        hub_(shared_->options.stream_hub),
        filter_(std::move(filter)),
        remote_(std::move(remote)),
        request_(std::move(request)),
        close_timer_(ws_.get_executor()) {
    ++shared_->active;
  }

  ~WsSession() override {
    Abandon();
    if (--shared_->active == 0 && shared_->on_idle) shared_->on_idle();
  }

  void Start() {
    net::dispatch(ws_.get_executor(), [self = this->shared_from_this()] { self->Accept(); });
  }

  void Shutdown() override {
    net::post(ws_.get_executor(), [self = this->shared_from_this()] {
      self->shutting_down_ = true;
      if (self->accepted_) self->StartClose({1001, "server shutting down"});
    });
  }

  void Abandon() override {
    if (client_) client_->Detach();
  }

 private:
  void Accept() {
    const StreamHubOptions& options = hub_->options();
    beast::get_lowest_layer(ws_).expires_never();  // the WebSocket keeps its own time
    websocket::stream_base::timeout timeout{};
    timeout.handshake_timeout = Seconds(options.close_timeout_s);
    // Beast pings after half the idle time without a frame from the client, and closes after the
    // whole of it: a ping every ping_interval_s, as long again for the answer.
    timeout.idle_timeout = Seconds(2 * options.ping_interval_s);
    timeout.keep_alive_pings = true;
    ws_.set_option(timeout);
    ws_.set_option(websocket::stream_base::decorator(
        [server = shared_->options.server_header](websocket::response_type& res) {
          res.set(http::field::server, server);
          for (const auto& [name, value] : TransportHeaders(kIsTls<Stream>)) res.set(name, value);
        }));
    ws_.read_message_max(api::kMaxStreamClientMessageBytes);
    // A small kernel send buffer, so that a client that stops reading shows as a write that does
    // not finish (and the hub coalesces, then closes it) rather than as megabytes Linux would
    // otherwise buffer for it by autotuning.
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().set_option(
        net::socket_base::send_buffer_size(kStreamSendBufferBytes), ignored);
    ws_.async_accept(request_, [self = this->shared_from_this()](beast::error_code ec) {
      self->request_ = {};
      if (ec) return self->Fail(ec, "ws_accept");
      self->OnAccepted();
    });
  }

  void OnAccepted() {
    accepted_ = true;
    std::weak_ptr<WsSession> weak = this->weak_from_this();
    auto executor = ws_.get_executor();
    client_ = hub_->Connect(filter_, [weak, executor] {
      net::post(executor, [weak] {
        if (auto self = weak.lock()) self->OnWake();
      });
    });
    shared_->logger->Info("ws_open",
                          {{"remote", remote_}, {"path", std::string(api::kStreamPath)}});
    ws_.text(true);
    if (shutting_down_) return StartClose({1001, "server shutting down"});
    Read();
    Pump();
  }

  void OnWake() {
    if (closing_ || !client_) return;
    if (writing_) {
      if (auto close = client_->TakeClose()) StartClose(*close);
      return;
    }
    Pump();
  }

  void Pump() {
    if (closing_ || writing_) return;
    std::optional<StreamClient::Item> item = client_->Next();
    if (!item) return;  // idle until the hub wakes us
    if (item->close) return StartClose(*item->close);
    writing_ = true;
    current_ = std::move(item->text);
    ws_.async_write(net::buffer(*current_),
                    [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                      self->writing_ = false;
                      self->current_.reset();
                      if (ec) return self->Fail(ec, "ws_write");
                      self->client_->Sent();
                      self->Pump();
                    });
  }

  void Read() {
    ws_.async_read(read_buffer_,
                   [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                     if (ec) return self->Fail(ec, "ws_read");
                     std::string text = beast::buffers_to_string(self->read_buffer_.data());
                     self->read_buffer_.consume(self->read_buffer_.size());
                     if (!self->closing_) {
                       if (self->ws_.got_text()) {
                         self->client_->Receive(text);
                       } else {
                         self->client_->Receive("binary frame");  // answered as an error in words
                       }
                     }
                     self->Read();
                   });
  }

  // Sends the close frame (after a write in flight, if any); the socket goes when the client
  // answers, or after close_timeout_s in any case.
  void StartClose(const StreamClose& close) {
    if (closing_) return;
    closing_ = true;
    shared_->logger->Info("ws_closing",
                          {{"remote", remote_}, {"code", close.code}, {"reason", close.reason}});
    close_timer_.expires_after(Seconds(hub_->options().close_timeout_s));
    close_timer_.async_wait([self = this->shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->CloseSocket();
    });
    ws_.async_close(
        websocket::close_reason(static_cast<websocket::close_code>(close.code), close.reason),
        [self = this->shared_from_this()](beast::error_code ec) {
          if (ec) return self->Fail(ec, "ws_close");
          // The read loop sees the client's close answer and ends the session.
        });
  }

  void Fail(beast::error_code ec, const char* what) {
    if (ec != net::error::operation_aborted && ec != websocket::error::closed) {
      shared_->logger->Debug("ws_error",
                             {{"remote", remote_}, {"op", what}, {"error", ec.message()}});
    }
    if (ec == websocket::error::closed && !closing_) {
      shared_->logger->Info("ws_closed_by_client", {{"remote", remote_}});
    }
    CloseSocket();
  }

  void CloseSocket() {
    closing_ = true;
    close_timer_.cancel();
    http_internal::CloseSocket(ws_);
    if (client_) client_->Detach();
  }

  std::shared_ptr<ssl::context> tls_context_;  // before ws_: outlives it
  websocket::stream<Stream> ws_;
  std::shared_ptr<Shared> shared_;
  StreamHub* hub_;
  api::StreamFilter filter_;
  std::string remote_;
  http::request<http::string_body> request_;  // the upgrade request, until accepted
  net::steady_timer close_timer_;
  std::shared_ptr<StreamClient> client_;
  std::shared_ptr<const std::string> current_;  // the message being written
  beast::flat_buffer read_buffer_;
  bool accepted_ = false;
  bool writing_ = false;
  bool closing_ = false;
  bool shutting_down_ = false;
};

}  // namespace campos::server::http_internal
