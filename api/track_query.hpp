// The query parameters of /api/v1/tracks, /api/v1/tracks/{id} and /api/v1/tracks/points,
// parsed and checked at the door (tracks_resource.cpp answers with them): names and values are
// decoded by the one rule of every query (api/http.hpp), and a bad parameter is a 400 problem
// naming it. Plain functions of values: thread-compatible.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "api/http.hpp"
#include "api/track_repository.hpp"

namespace campos::api {

// MOT frames per second by default: the service's default stream rate (points stored per second).
inline constexpr double kDefaultMotFps = 10;

// In a namespace of its own, so that its kJson does not shadow problem.hpp's api::kJson (the
// media type) wherever both are seen.
namespace track_format {
enum class TrackFormat { kJson, kGeoJson, kCsv, kNdjson, kMot };
}  // namespace track_format
using track_format::TrackFormat;

// The formats of the list and of one track.
inline constexpr std::initializer_list<TrackFormat> kTrackFormats = {
    TrackFormat::kJson, TrackFormat::kGeoJson, TrackFormat::kCsv, TrackFormat::kMot};

// The query string as name -> value, percent-decoded. Also keeps the raw pairs for Link headers.
struct TrackParams {
  std::map<std::string, std::string, std::less<>> values;
  std::vector<std::pair<std::string, std::string>> raw;  // as received, still encoded
};

// 400: "query parameter 'name': detail", naming the parameter as the problem's field.
Response BadParameter(std::string name, std::string detail);

// Splits and decodes the query; refuses unknown, repeated and undecodable parameters (a typo
// such as "form=" must not silently widen the answer).
std::optional<TrackParams> ParseTrackParams(std::string_view target,
                                            std::initializer_list<std::string_view> known,
                                            Response* error);

// A whole decimal number, sign allowed; nothing for anything else.
std::optional<std::int64_t> ParseInt(std::string_view text);

// format=, one of `allowed` (json when absent).
std::optional<TrackFormat> ParseFormat(const TrackParams& query,
                                       std::initializer_list<TrackFormat> allowed, Response* error);

// fps (format=mot only; a number in (0, 1000]) and the frame origin `from`, which mot needs.
bool ParseMot(const TrackParams& query, TrackFormat format, std::optional<std::int64_t> from,
              double* fps, Response* error);

// from and to, checked alone and together.
bool ParseWindow(const TrackParams& query, std::optional<std::int64_t>* from,
                 std::optional<std::int64_t>* to, Response* error);

// The list's window, filters (bbox, camera), limit and cursor.
std::optional<TrackQuery> ParseTrackQuery(const TrackParams& query, Response* error);

// The bulk query's parameters (GET /api/v1/tracks/points), defaults filled in.
struct PointsRequest {
  PointsQuery query;
  TrackFormat format = TrackFormat::kJson;
  double fps = kDefaultMotFps;
};

std::optional<PointsRequest> ParsePointsRequest(const TrackParams& query, Response* error);

}  // namespace campos::api
