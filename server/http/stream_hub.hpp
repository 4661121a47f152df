// The fan-out of the live stream: fusion publishes positions, camera states and track ends; the
// hub serialises each once per distinct client filter and puts it on every client's bounded
// outgoing queue; the transport (server/http_server.cpp) drains one queue per WebSocket.
//
// Queue policy, per client: at most max_queue_messages messages and max_queue_bytes bytes.
//   - positions coalesce: a new frame replaces the one still waiting, so a client that falls
//     behind gets the newest positions, not a backlog (counted in positions_coalesced);
//   - camera, track_end and the hub's own answers are kept; when the queue is full the oldest
//     waiting message is dropped (counted in messages_dropped);
//   - a client that has had something waiting with no write finishing for slow_client_timeout_s
//     is closed with 1008 "too slow" (counted in slow_clients_disconnected).
// Publishing takes a short lock per client and never waits for a socket: no client slows the
// publisher or the others.
//
// Thread safety: every member function is thread-safe. The hub must outlive every StreamClient
// it made (in practice: construct it before the HttpServer, destroy it after).
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "api/stream_messages.hpp"
#include "engine/thread_annotations.hpp"

namespace campos::server {

struct StreamHubOptions {
  std::size_t max_queue_messages = 64;    // per client
  std::size_t max_queue_bytes = 1 << 20;  // per client
  double slow_client_timeout_s = 10;      // no write finishing this long while behind: closed
  // The transport pings a client that sent nothing for this long, and closes the connection
  // when nothing (not even the pong) arrives for as long again (Beast's keep-alive pings).
  double ping_interval_s = 20;
  // A close handshake that has not finished after this long ends with the socket closed.
  double close_timeout_s = 5;

  bool IsValid(std::string* error) const;
};

using StreamHubStats = api::StreamStats;

// A WebSocket close the transport should send: 1000 normal, 1001 going away, 1008 policy.
struct StreamClose {
  int code = 1000;
  std::string reason;
};

class StreamHub;

// One connection's side of the hub, used by the transport on its own strand (one caller at a
// time for Next/Sent/Receive); the hub fills the queue from the publisher's thread.
class StreamClient {
 public:
  // Called, with no hub lock held by the caller, when something became ready while the transport
  // was idle (after a Next() that returned nothing) or when a close was requested. Must not block.
  using Wake = std::function<void()>;

  struct Item {
    std::shared_ptr<const std::string> text;  // a message to send, or
    std::optional<StreamClose> close;         // the close to send, after which nothing more
  };

  // The next thing to send. Nothing: the queue is empty; `wake` runs when that changes.
  std::optional<Item> Next();
  // The close requested (too slow, shutting down) even while a write is still in flight.
  std::optional<StreamClose> TakeClose();
  // The text of the last Next() was written.
  void Sent();
  // A message from the client (a subscribe): answered with "subscribed" or "error" on the queue.
  void Receive(std::string_view text);
  // The connection ended: the hub forgets this client (the transport must call it). Idempotent.
  void Detach();

  api::StreamFilter filter() const;

 private:
  friend class StreamHub;
  struct Entry {
    std::shared_ptr<const std::string> text;
    bool positions = false;
  };
  StreamClient(StreamHub* hub, api::StreamFilter filter, Wake wake);
  void EnqueueLocked(std::shared_ptr<const std::string> text, bool positions,
                     std::chrono::steady_clock::time_point now) REQUIRES(mutex_);
  void RequestCloseLocked(StreamClose close) REQUIRES(mutex_);
  void WakeLocked() REQUIRES(mutex_);

  StreamHub* const hub_;
  mutable Mutex mutex_;
  api::StreamFilter filter_ GUARDED_BY(mutex_);
  Wake wake_ GUARDED_BY(mutex_);  // empty once detached
  std::deque<Entry> queue_ GUARDED_BY(mutex_);
  std::size_t queue_bytes_ GUARDED_BY(mutex_) = 0;
  bool idle_ GUARDED_BY(mutex_) = false;                 // waits for a wake
  bool in_flight_ GUARDED_BY(mutex_) = false;            // a write is running
  std::optional<StreamClose> close_ GUARDED_BY(mutex_);  // to send
  bool closing_ GUARDED_BY(mutex_) = false;              // nothing more queued
  bool detached_ GUARDED_BY(mutex_) = false;
  std::chrono::steady_clock::time_point progress_ GUARDED_BY(mutex_);  // last write or start
};

class StreamHub {
 public:
  explicit StreamHub(StreamHubOptions options = {});
  ~StreamHub();
  StreamHub(const StreamHub&) = delete;
  StreamHub& operator=(const StreamHub&) = delete;

  const StreamHubOptions& options() const { return options_; }

  // From fusion's thread (any thread). Never block on a client.
  void PublishPositions(const api::PositionsMessage& message);
  void PublishCamera(const api::CameraMessage& message);
  void PublishTrackEnd(const api::TrackEndMessage& message);

  // Messages sent first to every new client (the cameras' current states, say). Called on the
  // transport's thread for each connection; must be thread-safe and quick.
  void SetWelcome(std::function<std::vector<std::string>()> welcome);

  StreamHubStats Stats() const;

  // Asks every client to close with 1001 "server shutting down"; new clients are still taken.
  void CloseAll();

  // For the transport: a new connection with its filter. `wake` as in StreamClient::Wake.
  std::shared_ptr<StreamClient> Connect(api::StreamFilter filter, StreamClient::Wake wake);

 private:
  friend class StreamClient;
  // `text_for` gives a filter's text, or null when the message is not for that filter.
  using TextFor = std::function<std::shared_ptr<const std::string>(const api::StreamFilter&)>;
  void Publish(bool positions, const TextFor& text_for) EXCLUDES(mutex_);
  void Forget(StreamClient* client) EXCLUDES(mutex_);

  const StreamHubOptions options_;
  mutable Mutex mutex_;
  std::vector<std::shared_ptr<StreamClient>> clients_ GUARDED_BY(mutex_);
  std::function<std::vector<std::string>()> welcome_ GUARDED_BY(mutex_);
  std::int64_t clients_total_ GUARDED_BY(mutex_) = 0;
  // Counters updated under a client's mutex; atomics so Stats needs no client lock for them.
  struct Counters;
  std::unique_ptr<Counters> counters_;
};

}  // namespace campos::server
