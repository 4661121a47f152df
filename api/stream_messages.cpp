#include "api/stream_messages.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>

#include "api/problem.hpp"

namespace campos::api {
namespace {

using nlohmann::json;
using nlohmann::ordered_json;

// Rounds to 1/scale (1e3: millimetres) so that frames stay short; NaN and infinities become null.
ordered_json Rounded(double value, double scale) {
  if (!std::isfinite(value)) return nullptr;
  double r = std::round(value * scale) / scale;
  return r == 0 ? 0.0 : r;  // no "-0.0"
}

std::string Dump(const ordered_json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::vector<std::string_view> Split(std::string_view text, char separator) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    std::size_t end = text.find(separator, start);
    parts.push_back(text.substr(start, end == std::string_view::npos ? end : end - start));
    if (end == std::string_view::npos) return parts;
    start = end + 1;
  }
}

bool ParseNumber(std::string_view text, double* value) {
  if (text.empty() || text.front() == '+') return false;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return ec == std::errc() && end == text.data() + text.size() && std::isfinite(*value);
}

void SortUnique(std::vector<std::int64_t>* ids) {
  std::sort(ids->begin(), ids->end());
  ids->erase(std::unique(ids->begin(), ids->end()), ids->end());
}

engine::Status CheckBbox(const std::array<double, 4>& b, const std::string& what) {
  if (b[0] > b[2] || b[1] > b[3]) {
    return engine::InvalidArgument(what + " must be min_x,min_y,max_x,max_y with min <= max");
  }
  return engine::Status::Ok();
}

ordered_json FilterJson(const StreamFilter& filter) {
  ordered_json j;
  j["cameras"] = filter.cameras ? ordered_json(*filter.cameras) : ordered_json(nullptr);
  j["bbox"] = filter.bbox ? ordered_json(*filter.bbox) : ordered_json(nullptr);
  return j;
}

// A message's text: its type and the time it was made, then `fields` in their order.
std::string MessageJson(const char* type, std::int64_t time_ms, ordered_json fields) {
  ordered_json j;
  j["type"] = type;
  j["time"] = time_ms;
  for (auto& [key, value] : fields.items()) j[key] = std::move(value);
  return Dump(j);
}

}  // namespace

bool StreamFilter::Passes(const StreamTarget& target) const {
  if (bbox) {
    const auto& b = *bbox;
    if (!(target.x_m >= b[0] && target.x_m <= b[2] && target.y_m >= b[1] && target.y_m <= b[3])) {
      return false;
    }
  }
  if (cameras) {
    bool any = std::any_of(target.cameras.begin(), target.cameras.end(), [this](std::int64_t c) {
      return std::binary_search(cameras->begin(), cameras->end(), c);
    });
    if (!any) return false;
  }
  return true;
}

bool StreamFilter::PassesCamera(std::int64_t camera_id) const {
  return !cameras || std::binary_search(cameras->begin(), cameras->end(), camera_id);
}

bool StreamFilter::PassesTrackEnd(const std::vector<std::int64_t>& track_cameras) const {
  return !cameras ||
         std::any_of(track_cameras.begin(), track_cameras.end(), [this](std::int64_t c) {
           return std::binary_search(cameras->begin(), cameras->end(), c);
         });
}

engine::Result<StreamFilter> ParseStreamQuery(std::string_view query) {
  StreamFilter filter;
  if (query.empty()) return filter;
  for (const QueryParam& param : SplitQuery(query)) {
    const std::string_view name = param.name;
    std::optional<std::string> decoded = PercentDecode(param.value);
    if (!param.has_value || !decoded) {
      return engine::InvalidArgument("query parameter '" + std::string(name) +
                                     "' needs a value (name=value, percent-encoded)");
    }
    const std::string& value = *decoded;
    if (name == "token") continue;
    if (name == "camera") {
      if (!filter.cameras) filter.cameras.emplace();
      for (std::string_view part : Split(value, ',')) {
        std::optional<std::int64_t> id = ParseId(part);
        if (!id) {
          return engine::InvalidArgument(
              "query parameter 'camera' must be camera ids (integers from 1) separated by "
              "commas, not '" +
              value + "'");
        }
        filter.cameras->push_back(*id);
      }
      continue;
    }
    if (name == "bbox") {
      std::vector<std::string_view> parts = Split(value, ',');
      std::array<double, 4> b{};
      bool ok = parts.size() == 4;
      for (std::size_t i = 0; ok && i < 4; ++i) ok = ParseNumber(parts[i], &b[i]);
      if (!ok) {
        return engine::InvalidArgument(
            "query parameter 'bbox' must be four finite numbers in metres, "
            "min_x,min_y,max_x,max_y, not '" +
            value + "'");
      }
      engine::Status checked = CheckBbox(b, "query parameter 'bbox'");
      if (!checked.ok()) return checked;
      filter.bbox = b;
      continue;
    }
    return engine::InvalidArgument("unknown query parameter '" + std::string(name) +
                                   "'; the stream takes camera, bbox and token");
  }
  if (filter.cameras) SortUnique(&*filter.cameras);
  return filter;
}

engine::Result<StreamFilter> ParseSubscribe(std::string_view text) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return engine::InvalidArgument("the message is not valid JSON");
  if (!j.is_object()) return engine::InvalidArgument("the message must be a JSON object");
  auto type = j.find("type");
  if (type == j.end() || !type->is_string()) {
    return engine::InvalidArgument("the message needs \"type\": \"subscribe\"");
  }
  if (*type != "subscribe") {
    return engine::InvalidArgument("unknown message type '" + type->get<std::string>() +
                                   "'; the server takes only \"subscribe\"");
  }
  StreamFilter filter;
  for (const auto& [key, value] : j.items()) {
    if (key == "type") continue;
    if (key == "cameras") {
      if (value.is_null()) continue;
      bool ok = value.is_array() && !value.empty();
      std::vector<std::int64_t> ids;
      for (const json& v : value) {
        if (!ok) break;
        ok = v.is_number_integer() && v.get<std::int64_t>() >= 1;
        if (ok) ids.push_back(v.get<std::int64_t>());
      }
      if (!ok) {
        return engine::InvalidArgument(
            "\"cameras\" must be a non-empty array of camera ids (integers from 1), or null for "
            "every camera");
      }
      SortUnique(&ids);
      filter.cameras = std::move(ids);
      continue;
    }
    if (key == "bbox") {
      if (value.is_null()) continue;
      bool ok = value.is_array() && value.size() == 4;
      std::array<double, 4> b{};
      for (std::size_t i = 0; ok && i < 4; ++i) {
        ok = value[i].is_number() && std::isfinite(value[i].get<double>());
        if (ok) b[i] = value[i].get<double>();
      }
      if (!ok) {
        return engine::InvalidArgument(
            "\"bbox\" must be four finite numbers in metres, [min_x, min_y, max_x, max_y], or "
            "null for everywhere");
      }
      engine::Status checked = CheckBbox(b, "\"bbox\"");
      if (!checked.ok()) return checked;
      filter.bbox = b;
      continue;
    }
    return engine::InvalidArgument("unknown field \"" + key +
                                   "\"; a subscribe message has type, cameras and bbox");
  }
  return filter;
}

std::optional<StreamFilter> AcceptStreamRequest(const Request& request, const Tokens& tokens,
                                                Response* rejection) {
  const Role role = RoleOf(request, tokens, /*query_allowed=*/true);
  if (auto refused = Refusal(request, Access::kViewerOrQuery, role)) {
    *rejection = std::move(*refused);
    return std::nullopt;
  }
  const std::string_view query = QueryOf(request.target);
  engine::Result<StreamFilter> filter = ParseStreamQuery(query);
  if (!filter.ok()) {
    *rejection = Problem(ProblemKind::kBadRequest, filter.status().message());
    return std::nullopt;
  }
  return std::move(filter).value();
}

std::string ToJson(const PositionsMessage& message, const StreamFilter& filter) {
  ordered_json targets = ordered_json::array();
  for (const StreamTarget& t : message.targets) {
    if (!filter.Passes(t)) continue;
    ordered_json j;
    j["id"] = t.id;
    j["x"] = Rounded(t.x_m, 1e3);
    j["y"] = Rounded(t.y_m, 1e3);
    j["vx"] = Rounded(t.vx_mps, 1e3);
    j["vy"] = Rounded(t.vy_mps, 1e3);
    j["cov"] = {Rounded(t.cov_xx, 1e6), Rounded(t.cov_xy, 1e6), Rounded(t.cov_yy, 1e6)};
    j["height"] = Rounded(t.height_m, 1e3);
    j["cameras"] = t.cameras;
    j["class"] = engine::ClassName(t.cls);
    targets.push_back(std::move(j));
  }
  return MessageJson(
      "positions", message.time_ms,
      {{"latest_capture", message.latest_capture_ms}, {"targets", std::move(targets)}});
}

std::string ToJson(const CameraMessage& message) {
  return MessageJson("camera", message.time_ms,
                     {{"camera", message.camera_id},
                      {"name", message.name},
                      {"state", message.state},
                      {"error", message.error}});
}

std::string ToJson(const TrackEndMessage& message) {
  return MessageJson(
      "track_end", message.time_ms,
      {{"id", message.id}, {"start", message.start_ms}, {"cameras", message.cameras}});
}

std::string SubscribedJson(std::int64_t time_ms, const StreamFilter& filter) {
  return MessageJson("subscribed", time_ms, FilterJson(filter));
}

std::string ErrorMessageJson(std::int64_t time_ms, std::string_view message) {
  return MessageJson("error", time_ms, {{"message", message}});
}

void AddStreamRoutes(Router* router) {
  // It needs the token as the WebSocket does (AcceptStreamRequest), so that a plain GET of its
  // URL tells a client whether the token is what its refused upgrade lacked.
  router->Add("GET", std::string(kStreamPath), Access::kViewerOrQuery,
              [](const Request& request, const PathParams&) {
                if (EqualsIgnoreCase(request.Header("Upgrade"), "websocket")) {
                  return Problem(ProblemKind::kUnavailable,
                                 "the live stream is not running on this server");
                }
                return Problem(ProblemKind::kBadRequest,
                               "this is a WebSocket endpoint: connect with a WebSocket client "
                               "(Upgrade: websocket), e.g. ws://HOST:PORT/api/v1/stream?camera=1");
              });
}

}  // namespace campos::api
