// Where the live service's results go, as live/ sees them: the stream of positions, camera
// states and track ends (in `campos serve` the WebSocket hub of server/http, adapted in
// serve.cpp: live/ never includes http/), and the track writer of server/store, which stores the
// points. The metrics are the third sink (metrics.hpp): they read the other two's counters.
#pragma once

#include <cstddef>
#include <cstdint>

#include "api/stream_messages.hpp"

namespace campos::server {

namespace store {
class TrackWriter;
}  // namespace store

// The stream's counters, for the metrics (the hub's queue policy: server/http/stream_hub.hpp).
using StreamSinkStats = api::StreamStats;

// The live stream's receiver. Called from the fusion thread (positions, track ends) and the
// control and capture threads (camera states); must be thread-safe and must never wait for a
// client.
class StreamSink {
 public:
  virtual ~StreamSink() = default;
  virtual void PublishPositions(const api::PositionsMessage& message) = 0;
  virtual void PublishCamera(const api::CameraMessage& message) = 0;
  virtual void PublishTrackEnd(const api::TrackEndMessage& message) = 0;
  virtual StreamSinkStats Stats() const = 0;
};

// The sinks a LiveService feeds; each may be null (no stream, no storage). They outlive it.
struct LiveSinks {
  StreamSink* stream = nullptr;
  store::TrackWriter* tracks = nullptr;
};

}  // namespace campos::server
