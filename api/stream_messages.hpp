// The messages of the WebSocket /api/v1/stream and their JSON, the client's filter (from the
// upgrade request's query string or a `subscribe` message), and the checks made before the
// upgrade (token, query). Every message is a JSON object with "type" and "time" (Unix ms, UTC):
//   {"type":"positions","time":1760000000123,"latest_capture":1760000000080,
//    "targets":[{"id":7,"x":1.234,"y":5.678,"vx":0.5,"vy":0,"cov":[0.01,0,0.01],"height":1.71,
//                "cameras":[1,3],"class":"person"}]}
//   {"type":"camera","time":...,"camera":1,"name":"lobby","state":"streaming","error":""}
//   {"type":"track_end","time":...,"id":7,"start":1759999990000}
//   {"type":"subscribed","time":...,"cameras":[1,3] | null,"bbox":[0,0,10,5] | null}
//   {"type":"error","time":...,"message":"..."}
// The client may send {"type":"subscribe","cameras":[1,2] | null,"bbox":[...] | null}; the
// server answers "subscribed" (the filter now in force) or "error" (the old filter stays).
// Plain functions of values: no sockets, no threads; thread-compatible.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "api/auth.hpp"
#include "api/http.hpp"
#include "api/router.hpp"
#include "engine/object_class.hpp"
#include "engine/status.hpp"

namespace campos::api {

inline constexpr std::string_view kStreamPath = "/api/v1/stream";
// A client's message larger than this is refused (the connection is closed with 1009).
inline constexpr std::size_t kMaxStreamClientMessageBytes = 4096;

// The counters of a stream's fan-out to its clients (server/http's hub keeps them, the metrics
// read them through server/live's sink).
struct StreamStats {
  std::size_t clients = 0;               // connected now
  std::size_t messages_queued = 0;       // waiting in the clients' queues now
  std::int64_t messages_sent = 0;        // written to a client, in total
  std::int64_t positions_coalesced = 0;  // positions frames replaced by a newer one before sent
  std::int64_t messages_dropped = 0;     // other messages dropped from a full queue
  std::int64_t slow_clients_disconnected = 0;
  std::int64_t clients_total = 0;  // connections ever accepted
};

// One world target as the stream shows it. Metres and metres per second in the world frame.
struct StreamTarget {
  long id = 0;  // the world track id
  double x_m = 0, y_m = 0;
  double vx_mps = 0, vy_mps = 0;
  double cov_xx = 0, cov_xy = 0, cov_yy = 0;  // position covariance, m^2
  double height_m = 0;                        // NaN: unknown (JSON null)
  std::vector<std::int64_t> cameras;          // the cameras that see it now
  // What it is (engine::ClassName: "person", "car", ...; "unknown" where the detector cannot
  // tell): the world track's class, engine::fuse::WorldTrack::cls.
  engine::ObjectClass cls = engine::ObjectClass::kUnknown;
};

struct PositionsMessage {
  std::int64_t time_ms = 0;
  // Capture time of the newest frame fusion took in; 0 when none.
  std::int64_t latest_capture_ms = 0;
  std::vector<StreamTarget> targets;
};

struct CameraMessage {
  std::int64_t time_ms = 0;
  std::int64_t camera_id = 0;
  std::string name;
  std::string state;  // api::CameraStateName: "connecting", "streaming", ...
  std::string error;  // the last error in words; "" when none
};

struct TrackEndMessage {
  std::int64_t time_ms = 0;
  long id = 0;
  std::int64_t start_ms = 0;
  std::vector<std::int64_t> cameras;  // every camera that saw it while reported, ascending
};

// What one client wants to see. Unset parts let everything through.
struct StreamFilter {
  std::optional<std::vector<std::int64_t>> cameras;  // sorted, unique, not empty
  std::optional<std::array<double, 4>> bbox;         // min_x, min_y, max_x, max_y in metres

  // In the bbox (edges included) and seen by any listed camera.
  bool Passes(const StreamTarget& target) const;
  // A camera message passes when no cameras are listed or this one is.
  bool PassesCamera(std::int64_t camera_id) const;
  // A track's end passes when no cameras are listed or one of `track_cameras` (ascending) is:
  // a client sees the end of every track its camera filter let it see.
  bool PassesTrackEnd(const std::vector<std::int64_t>& track_cameras) const;
  bool PassesAll() const { return !cameras && !bbox; }

  friend bool operator==(const StreamFilter&, const StreamFilter&) = default;
};

// From the upgrade request's query string (without the '?'): camera=1,3 (repeatable),
// bbox=min_x,min_y,max_x,max_y, token=... (checked by AcceptStreamRequest, ignored here).
// Values are percent-decoded as every query is (api/http.hpp: '+' is a space). kInvalidArgument
// naming the parameter.
engine::Result<StreamFilter> ParseStreamQuery(std::string_view query);

// A client's subscribe message. kInvalidArgument in words; absent or null fields mean "all".
engine::Result<StreamFilter> ParseSubscribe(std::string_view text);

// The checks before the upgrade. When `tokens` has any, the request needs the viewer's or the
// operator's, as "Authorization: Bearer <token>" or as ?token= (browsers cannot set headers on a
// WebSocket). On failure returns nothing and sets `rejection` to the 401 or 400 problem to answer.
std::optional<StreamFilter> AcceptStreamRequest(const Request& request, const Tokens& tokens,
                                                Response* rejection);

// Only the targets that pass `filter`.
std::string ToJson(const PositionsMessage& message, const StreamFilter& filter);
std::string ToJson(const CameraMessage& message);
std::string ToJson(const TrackEndMessage& message);
std::string SubscribedJson(std::int64_t time_ms, const StreamFilter& filter);
std::string ErrorMessageJson(std::int64_t time_ms, std::string_view message);

// GET /api/v1/stream without an upgrade (the transport upgrades WebSocket requests before the
// router sees them): a 400 that says how to connect. Keeps the route in the router, so that the
// OpenAPI document and the routes agree.
void AddStreamRoutes(Router* router);

}  // namespace campos::api
