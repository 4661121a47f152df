#include "server/live/metrics.hpp"

#include <initializer_list>
#include <sstream>

namespace campos::server {
namespace {

std::string EscapeLabel(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

// A metric with one series and no labels.
struct Single {
  const char* name;
  const char* type;  // "counter" or "gauge"
  const char* help;
  double value;
};

void WriteHeader(std::ostream& out, const char* name, const char* type, const char* help) {
  out << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
}

void WriteSingles(std::ostream& out, std::initializer_list<Single> metrics) {
  for (const Single& m : metrics) {
    WriteHeader(out, m.name, m.type, m.help);
    out << m.name << ' ' << m.value << '\n';
  }
}

// A summary of two quantiles, the median and the 99th percentile.
void WriteSummary(std::ostream& out, const char* name, const char* help, double p50, double p99) {
  WriteHeader(out, name, "summary", help);
  out << name << "{quantile=\"0.5\"} " << p50 << '\n'
      << name << "{quantile=\"0.99\"} " << p99 << '\n';
}

void WriteCameras(std::ostream& out, const std::vector<CameraMetrics>& cameras) {
  std::vector<std::string> labels;
  for (const auto& c : cameras) {
    labels.push_back("camera=\"" + std::to_string(c.id) + "\",name=\"" + EscapeLabel(c.name) +
                     "\"");
  }
  // Each value keeps its own type (int, long, double), printed as such.
  auto family = [&](const char* name, const char* type, const char* help, auto value) {
    WriteHeader(out, name, type, help);
    for (std::size_t i = 0; i < cameras.size(); ++i) {
      out << name << '{' << labels[i] << "} " << value(cameras[i].status) << '\n';
    }
  };
  using St = api::CameraStatus;
  family("campos_camera_up", "gauge", "1 while the camera streams",
         [](const St& st) { return st.state == api::CameraState::kStreaming ? 1 : 0; });
  family("campos_camera_positioning", "gauge", "1 when the camera has a usable calibration",
         [](const St& st) { return st.positioning ? 1 : 0; });
  family("campos_camera_frames_in_total", "counter", "frames read from the stream",
         [](const St& st) { return st.frames_in; });
  family("campos_camera_frames_processed_total", "counter", "frames through the pipeline",
         [](const St& st) { return st.frames_processed; });
  family("campos_camera_frames_dropped_total", "counter",
         "frames dropped because processing fell behind",
         [](const St& st) { return st.frames_dropped; });
  family("campos_camera_reconnects_total", "counter", "stream reconnections",
         [](const St& st) { return st.reconnects; });
  family("campos_camera_fps_in", "gauge", "frames read per second (last 5 s)",
         [](const St& st) { return st.fps_in; });
  family("campos_camera_fps_out", "gauge", "frames processed per second (last 5 s)",
         [](const St& st) { return st.fps_out; });
  family("campos_camera_processing_ms", "gauge", "pipeline time per frame, median of recent frames",
         [](const St& st) { return st.processing_ms; });
  family("campos_camera_latency_ms", "gauge",
         "capture to the end of processing, median of recent frames",
         [](const St& st) { return st.latency_ms; });
  family("campos_camera_tracks", "gauge", "image tracks the camera follows now",
         [](const St& st) { return st.tracks; });
  // One series a class (docs/reliability.md): refused, no_route, unauthorized, not_found,
  // timeout, codec, closed, other.
  WriteHeader(out, "campos_camera_stream_failures_total", "counter",
              "failed opens and reads of the camera's stream (and stalls), by class");
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    for (const auto& [reason, count] : cameras[i].status.failures) {
      out << "campos_camera_stream_failures_total{" << labels[i] << ",reason=\"" << reason << "\"} "
          << count << '\n';
    }
  }
}

void WriteFusion(std::ostream& out, const FusionMetrics& f) {
  WriteSingles(
      out, {{"campos_fusion_scans_total", "counter", "camera scans taken by fusion",
             static_cast<double>(f.scans)},
            {"campos_fusion_scans_dropped_total", "counter",
             "scans dropped: the fusion queue was full", static_cast<double>(f.scans_dropped)},
            {"campos_fusion_out_of_order_total", "counter",
             "scans older than one already fused, dropped", static_cast<double>(f.out_of_order)},
            {"campos_fusion_tracks_confirmed_total", "counter", "world tracks confirmed",
             static_cast<double>(f.tracks_confirmed)},
            {"campos_fusion_tracks_ended_total", "counter", "reported world tracks ended",
             static_cast<double>(f.tracks_ended)},
            {"campos_fusion_targets", "gauge", "targets in the last positions message",
             static_cast<double>(f.targets)}});
  WriteSummary(out, "campos_stream_latency_ms",
               "capture of the newest fused frame to the positions message, recent quantiles",
               f.latency_p50_ms, f.latency_p99_ms);
}

void WriteStream(std::ostream& out, const StreamSinkStats& h) {
  WriteSingles(
      out, {{"campos_ws_clients", "gauge", "WebSocket clients connected",
             static_cast<double>(h.clients)},
            {"campos_ws_clients_total", "counter", "WebSocket connections accepted",
             static_cast<double>(h.clients_total)},
            {"campos_ws_messages_sent_total", "counter", "WebSocket messages written",
             static_cast<double>(h.messages_sent)},
            {"campos_ws_messages_queued", "gauge", "WebSocket messages waiting in client queues",
             static_cast<double>(h.messages_queued)},
            {"campos_ws_positions_coalesced_total", "counter",
             "positions messages replaced by a newer one before a slow client took them",
             static_cast<double>(h.positions_coalesced)},
            {"campos_ws_messages_dropped_total", "counter",
             "camera and track_end messages dropped from a full client queue",
             static_cast<double>(h.messages_dropped)},
            {"campos_ws_slow_clients_disconnected_total", "counter",
             "clients closed because they could not keep up",
             static_cast<double>(h.slow_clients_disconnected)}});
}

void WriteTracks(std::ostream& out, const store::TrackWriterStats& w) {
  WriteSingles(
      out, {{"campos_db_points_written_total", "counter", "track points committed",
             static_cast<double>(w.points_written)},
            {"campos_db_batches_total", "counter", "write transactions committed",
             static_cast<double>(w.batches)},
            {"campos_db_points_dropped_total", "counter",
             "points dropped: the write queue was full", static_cast<double>(w.points_dropped)},
            {"campos_db_write_errors_total", "counter", "failed write transactions",
             static_cast<double>(w.write_errors)},
            {"campos_db_queue_depth", "gauge", "points waiting to be written",
             static_cast<double>(w.queue_depth)},
            {"campos_db_write_failing", "gauge",
             "1 while the last write of track points failed (disk full, read-only); 0 otherwise",
             w.last_error.empty() ? 0.0 : 1.0}});
  WriteSummary(out, "campos_db_write_ms", "write transaction time, recent quantiles",
               w.p50_write_ms, w.p99_write_ms);
}

}  // namespace

std::string PrometheusText(const std::vector<CameraMetrics>& cameras, const FusionMetrics& fusion,
                           const std::optional<StreamSinkStats>& stream,
                           const std::optional<store::TrackWriterStats>& tracks) {
  std::ostringstream out;
  out.precision(10);
  WriteCameras(out, cameras);
  WriteFusion(out, fusion);
  if (stream) WriteStream(out, *stream);
  if (tracks) WriteTracks(out, *tracks);
  return out.str();
}

}  // namespace campos::server
