#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include "tests/support/ws_client.hpp"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace campos::testing {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

struct WsClient::Impl {
  Impl() : ws(ioc) {}

  // Runs the io_context until `done` or the deadline. False on timeout.
  bool RunUntil(const bool& done, Clock::time_point deadline) {
    while (!done) {
      auto now = Clock::now();
      if (now >= deadline) return false;
      if (ioc.stopped()) ioc.restart();
      ioc.run_one_for(deadline - now);
    }
    return true;
  }

  void Ended(beast::error_code ec) {
    closed = true;
    // A close frame may have arrived even when what followed failed (the server gave up on our
    // answer and closed the socket): the reason is known then too.
    if (ec == websocket::error::closed || ws.reason().code != websocket::close_code::none) {
      close_code = ws.reason().code;
      close_reason = std::string(ws.reason().reason.data(), ws.reason().reason.size());
    } else if (error.empty()) {
      error = ec.message();
    }
  }

  net::io_context ioc;
  websocket::stream<tcp::socket> ws;
  beast::flat_buffer buffer;
  bool connected = false;
  int status = 0;
  std::string body;
  std::string error;
  bool reading = false;    // an async_read is pending
  bool read_done = false;  // ... and it finished, with read_ec
  beast::error_code read_ec;
  bool closed = false;
  int close_code = 0;
  std::string close_reason;
};

WsClient::WsClient(int port, const std::string& target, WsClientOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  beast::error_code ec;
  tcp::socket& socket = d.ws.next_layer();
  socket.open(tcp::v4(), ec);
  if (!ec && options.receive_buffer_bytes > 0) {
    socket.set_option(net::socket_base::receive_buffer_size(options.receive_buffer_bytes), ec);
  }
  if (!ec) {
    socket.connect(
        tcp::endpoint(net::ip::address_v4::loopback(), static_cast<unsigned short>(port)), ec);
  }
  if (ec) {
    d.error = "connect: " + ec.message();
    return;
  }
  d.ws.set_option(
      websocket::stream_base::decorator([headers = options.headers](websocket::request_type& req) {
        for (const auto& [name, value] : headers) req.set(name, value);
      }));
  websocket::response_type response;
  bool done = false;
  std::string host = "127.0.0.1:" + std::to_string(port);
  d.ws.async_handshake(response, host, target, [&](beast::error_code hec) {
    ec = hec;
    done = true;
  });
  if (!d.RunUntil(done, Clock::now() + options.connect_timeout)) {
    d.error = "handshake: timed out";
    socket.close(ec);
    d.RunUntil(done, Clock::now() + std::chrono::seconds(5));
    return;
  }
  d.status = static_cast<int>(response.result_int());
  if (ec) {
    d.error = "handshake: " + ec.message();
    d.body = response.body();
    return;
  }
  d.connected = true;
  d.ws.text(true);
}

WsClient::~WsClient() {
  Impl& d = *impl_;
  beast::error_code ignored;
  d.ws.next_layer().close(ignored);
  if (d.reading) d.RunUntil(d.read_done, Clock::now() + std::chrono::seconds(5));
}

bool WsClient::connected() const { return impl_->connected; }
int WsClient::status() const { return impl_->status; }
const std::string& WsClient::body() const { return impl_->body; }
const std::string& WsClient::error() const { return impl_->error; }
bool WsClient::closed() const { return impl_->closed; }
int WsClient::close_code() const { return impl_->close_code; }
const std::string& WsClient::close_reason() const { return impl_->close_reason; }

bool WsClient::Send(const std::string& text) {
  Impl& d = *impl_;
  if (!d.connected || d.closed) return false;
  bool done = false;
  beast::error_code ec;
  d.ws.async_write(net::buffer(text), [&](beast::error_code wec, std::size_t) {
    ec = wec;
    done = true;
  });
  // A pending read may complete meanwhile; it stays recorded in read_done for the next Read.
  if (!d.RunUntil(done, Clock::now() + std::chrono::seconds(30))) {
    d.error = "send: timed out";
    return false;
  }
  if (ec) {
    d.error = "send: " + ec.message();
    return false;
  }
  return true;
}

std::optional<std::string> WsClient::Read(std::chrono::milliseconds timeout) {
  Impl& d = *impl_;
  if (!d.connected || d.closed) return std::nullopt;
  if (!d.reading) {
    d.reading = true;
    d.read_done = false;
    d.ws.async_read(d.buffer, [&d](beast::error_code ec, std::size_t) {
      d.read_ec = ec;
      d.read_done = true;
    });
  }
  if (!d.RunUntil(d.read_done, Clock::now() + timeout)) return std::nullopt;
  d.reading = false;
  if (d.read_ec) {
    d.Ended(d.read_ec);
    return std::nullopt;
  }
  std::string text = beast::buffers_to_string(d.buffer.data());
  d.buffer.consume(d.buffer.size());
  return text;
}

bool WsClient::WaitClosed(std::chrono::milliseconds timeout) {
  auto deadline = Clock::now() + timeout;
  while (!impl_->closed) {
    auto now = Clock::now();
    if (now >= deadline || !impl_->connected) return impl_->closed;
    (void)Read(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now));
  }
  return true;
}

void WsClient::Close(std::chrono::milliseconds timeout) {
  Impl& d = *impl_;
  if (!d.connected || d.closed) return;
  bool done = false;
  d.ws.async_close(websocket::close_code::normal, [&](beast::error_code) { done = true; });
  auto deadline = Clock::now() + timeout;
  d.RunUntil(done, deadline);
  if (d.reading) d.RunUntil(d.read_done, deadline);
  d.closed = true;
}

}  // namespace campos::testing
