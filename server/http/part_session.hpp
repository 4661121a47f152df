// The session of a streamed response (api::PartStream: the live MJPEG), handed over by an HTTP
// session (http_session.hpp). Internal to server/http/http_server.cpp.
#pragma once

#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include "server/http/connection.hpp"

namespace campos::server::http_internal {

// A streamed response (api::Response::stream, the live MJPEG): the header and the prologue, then
// a part at each tick of the stream's rate while the client is within its byte rate and has
// taken the previous part; ticks are skipped (counted) otherwise, so a slow client gets fewer
// frames and never a backlog, and holds nothing but its socket. A read stays pending all along,
// so that a client that goes away is noticed (end of file, reset) even while no part is due.
// Ends when the client leaves, a write fails, the stream ends (kEnd) or the server stops. Over a
// TlsStream the end sends close_notify (within kDrainTimeout) unless a part is being written,
// which would cut a record: then the socket closes at once, as a PlainStream's always does.
constexpr int kPartsSendBufferBytes = 256 << 10;

template <typename Stream>
class PartSession : public Connection, public std::enable_shared_from_this<PartSession<Stream>> {
 public:
  // `tls_context`: a TlsStream's context, kept as long as the stream (null for a PlainStream).
  PartSession(Stream&& stream, std::shared_ptr<Shared> shared, std::string remote,
              std::string target, std::shared_ptr<api::PartStream> parts, std::string header,
              std::shared_ptr<ssl::context> tls_context)
      : tls_context_(std::move(tls_context)),
        stream_(std::move(stream)),
        shared_(std::move(shared)),
        remote_(std::move(remote)),
        target_(std::move(target)),
        parts_(std::move(parts)),
        header_(std::move(header)),
        timer_(stream_.get_executor()),
        rate_(shared_->options.mjpeg_bytes_per_second),
        tokens_(rate_) {
    ++shared_->active;
    ++shared_->parts_total;
  }

  ~PartSession() override {
    double seconds = std::chrono::duration<double>(Clock::now() - opened_).count();
    shared_->logger->Info("mjpeg_closed", {{"remote", remote_},
                                           {"target", api::RedactTokens(target_).substr(0, 256)},
                                           {"parts", sent_},
                                           {"skipped", skipped_},
                                           {"bytes", bytes_},
                                           {"seconds", std::round(seconds * 1000) / 1000},
                                           {"reason", end_reason_}});
    --shared_->parts_open;  // taken by the Session that handed the connection over
    if (--shared_->active == 0 && shared_->on_idle) shared_->on_idle();
  }

  void Start() {
    net::dispatch(stream_.get_executor(),
                  [self = this->shared_from_this()] { self->WriteHeader(); });
  }

  void Shutdown() override {
    net::post(stream_.get_executor(),
              [self = this->shared_from_this()] { self->End("server stopping"); });
  }

 private:
  void WriteHeader() {
    if (ended_) return;
    // The connection lasts as long as the client watches.
    beast::get_lowest_layer(stream_).expires_never();
    beast::error_code ignored;
    // Some frames' worth: a client that reads slower than the parts come shows as a write that
    // does not finish (its next ticks are skipped), not as megabytes buffered for it.
    beast::get_lowest_layer(stream_).socket().set_option(
        net::socket_base::send_buffer_size(kPartsSendBufferBytes), ignored);
    writing_ = true;
    net::async_write(stream_, net::buffer(header_),
                     [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                       self->writing_ = false;
                       if (ec) return self->End("write failed: " + ec.message());
                       self->last_refill_ = Clock::now();
                       self->Read();
                       self->Tick();  // the first picture at once, then on the shared ticks
                     });
  }

  // Bytes from the client are not expected (a browser sends none); they are read and dropped.
  void Read() {
    reading_ = true;
    stream_.async_read_some(net::buffer(read_buffer_), [self = this->shared_from_this()](
                                                           beast::error_code ec, std::size_t) {
      self->reading_ = false;
      if (self->ended_) return self->Goodbye();  // End() cancelled this read
      if (ec) {
        return self->End(ec == net::error::eof || ec == ssl::error::stream_truncated
                             ? "client left"
                             : "read: " + ec.message());
      }
      self->Read();
    });
  }

  // The next multiple of the period on the steady clock: clients at one rate tick together.
  void Schedule() {
    if (ended_) return;
    const double fps = parts_->parts_per_second();
    const double now_s = std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
    const double next_s = (std::floor(now_s * fps) + 1) / fps;
    timer_.expires_at(Clock::time_point(
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(next_s))));
    timer_.async_wait([self = this->shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->Tick();
    });
  }

  void Tick() {
    if (ended_) return;
    // A token bucket of one second at the client's byte rate; a part may take it into debt, which
    // later ticks pay back by being skipped. So over any time T the client gets at most
    // rate * (T + 1 s) bytes plus one part.
    const auto now = Clock::now();
    tokens_ = std::min(rate_,
                       tokens_ + rate_ * std::chrono::duration<double>(now - last_refill_).count());
    last_refill_ = now;
    if (writing_ || tokens_ < 0) {
      ++skipped_;
      ++shared_->parts_skipped;
      return Schedule();
    }
    api::PartStream::Part part;
    api::PartStream::Poll poll = parts_->Next(&part);
    if (poll == api::PartStream::Poll::kEnd) return End("stream ended");
    if (poll == api::PartStream::Poll::kPart) Write(std::move(part));
    Schedule();
  }

  void Write(api::PartStream::Part&& part) {
    current_ = std::move(part);
    const std::size_t size =
        current_.head.size() + (current_.body ? current_.body->size() : 0) + current_.tail.size();
    tokens_ -= static_cast<double>(size);
    writing_ = true;
    std::array<net::const_buffer, 3> buffers{
        net::buffer(current_.head),
        current_.body ? net::buffer(*current_.body) : net::const_buffer(),
        net::buffer(current_.tail)};
    net::async_write(stream_, buffers,
                     [self = this->shared_from_this(), size](beast::error_code ec, std::size_t) {
                       self->writing_ = false;
                       self->current_ = {};
                       if (ec) return self->End("write failed: " + ec.message());
                       ++self->sent_;
                       self->bytes_ += static_cast<std::int64_t>(size);
                       ++self->shared_->parts_sent;
                       self->shared_->parts_bytes += static_cast<std::int64_t>(size);
                     });
  }

  // Ends the connection: what is pending (the read, a write, the timer) ends with an error and
  // lets go of the session. A plain socket closes now; TLS says goodbye first (Goodbye), once
  // the pending read has let go of the stream, unless a write is still in flight.
  void End(std::string reason) {
    if (ended_) return;
    ended_ = true;
    end_reason_ = std::move(reason);
    timer_.cancel();
    if constexpr (kIsTls<Stream>) {
      if (!writing_) {
        if (!reading_) return Goodbye();
        beast::error_code ignored;
        beast::get_lowest_layer(stream_).socket().cancel(ignored);  // then Goodbye
        return;
      }
    }
    CloseSocket(stream_);
  }

  // After End, with nothing pending on the stream: TLS's close_notify, then the socket closes.
  void Goodbye() {
    if constexpr (kIsTls<Stream>) {
      if (!writing_) {
        return SendCloseNotify(stream_,
                               [self = this->shared_from_this()] { CloseSocket(self->stream_); });
      }
    }
    CloseSocket(stream_);
  }

  std::shared_ptr<ssl::context> tls_context_;  // before stream_: outlives it
  Stream stream_;
  std::shared_ptr<Shared> shared_;
  std::string remote_;
  std::string target_;
  std::shared_ptr<api::PartStream> parts_;
  std::string header_;  // the response header and the body's prologue
  net::steady_timer timer_;
  api::PartStream::Part current_;  // the part being written
  std::array<char, 512> read_buffer_{};
  const double rate_;  // bytes per second
  double tokens_;      // bytes the client may be sent now
  Clock::time_point last_refill_ = Clock::now();
  const Clock::time_point opened_ = Clock::now();
  std::int64_t sent_ = 0;
  std::int64_t skipped_ = 0;
  std::int64_t bytes_ = 0;
  std::string end_reason_;
  bool writing_ = false;
  bool reading_ = false;  // a read is pending
  bool ended_ = false;
};

}  // namespace campos::server::http_internal
