// The metrics sink: the Prometheus text of GET /metrics. Every metric the live service exposes
// is named here, and only here (docs/live-service.md lists them): the cameras', fusion's, the
// stream's and the track writer's. The stages keep their own counters; this reads them.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "api/live_view.hpp"
#include "server/live/sinks.hpp"
#include "server/store/track_writer.hpp"

namespace campos::server {

// One running camera's status, for its series (labels camera="id",name="name").
struct CameraMetrics {
  std::int64_t id = 0;
  std::string name;
  api::CameraStatus status;
};

// The fusion stage's and the scan bus's counters.
struct FusionMetrics {
  long scans = 0;          // taken by fusion
  long scans_dropped = 0;  // the bus was full
  long out_of_order = 0;
  long tracks_confirmed = 0;
  long tracks_ended = 0;      // reported world tracks ended
  long targets = 0;           // in the last positions message
  double latency_p50_ms = 0;  // capture of the newest fused frame to the positions message
  double latency_p99_ms = 0;
};

// The text, in Prometheus' exposition format 0.0.4. `stream` and `tracks` absent: no series of
// theirs.
std::string PrometheusText(const std::vector<CameraMetrics>& cameras, const FusionMetrics& fusion,
                           const std::optional<StreamSinkStats>& stream,
                           const std::optional<store::TrackWriterStats>& tracks);

}  // namespace campos::server
