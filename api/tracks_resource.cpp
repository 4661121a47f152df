// /api/v1/tracks, /api/v1/tracks/{id} and /api/v1/tracks/points: stored world tracks and their
// points, as JSON, GeoJSON, CSV, NDJSON (the bulk points) or MOTChallenge rows. Query parameters
// are parsed and checked here; a bad one is a 400 problem naming it.
//
// MOTChallenge rows (format=mot) are "frame,id,bb_left,bb_top,bb_width,bb_height,conf,x,y,z" in
// world coordinates: frame = floor((t_ms - from) * fps / 1000) + 1 (1-based, frames of `fps`
// per second counted from the query's `from`), id = the world track id, the four box columns -1
// (no image box: these are fused world positions), conf 1, x and y the world position in metres,
// z 0 (the position is on the ground plane). A track has at most one row per frame (the first).
//
// Coordinates are metres in the site's world frame (x, y on the ground plane), never WGS84
// longitude/latitude. GeoJSON (RFC 7946) assumes WGS84 and allows another CRS only by prior
// agreement between the parties: this API is that agreement, stated in the OpenAPI document and in
// each collection's "campos:frame" member.
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <map>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/camera.hpp"
#include "api/problem.hpp"
#include "api/track_repository.hpp"

namespace campos::api {
namespace {

using nlohmann::ordered_json;

// Points per track a list export (GeoJSON, CSV) carries; GET /tracks/{id} reads more.
constexpr int kExportPointsPerTrack = 10000;
constexpr int kDefaultMaxPoints = 10000;
constexpr int kMaxMaxPoints = 100000;
// The bulk query's default decimation: about this many buckets across the window.
constexpr std::int64_t kDefaultBucketsPerWindow = 3600;
// MOT frames per second by default: the service's default stream rate (points stored per second).
constexpr double kDefaultMotFps = 10;
constexpr double kMaxMotFps = 1000;

enum class Format { kJson, kGeoJson, kCsv, kNdjson, kMot };
// The formats of the list and of one track.
constexpr std::initializer_list<Format> kTrackFormats = {Format::kJson, Format::kGeoJson,
                                                         Format::kCsv, Format::kMot};

// The query string as name -> value, percent-decoded. Also keeps the raw pairs for Link headers.
struct Query {
  std::map<std::string, std::string, std::less<>> values;
  std::vector<std::pair<std::string, std::string>> raw;  // as received, still encoded
};

Response BadParameter(std::string name, std::string detail) {
  std::string message = "query parameter '" + name + "': " + detail;
  return Problem(ProblemKind::kBadRequest, message, {{std::move(name), std::move(detail)}});
}

// Splits and decodes the query; refuses unknown, repeated and undecodable parameters (a typo
// such as "form=" must not silently widen the answer).
std::optional<Query> ParseQuery(std::string_view target,
                                std::initializer_list<std::string_view> known, Response* error) {
  Query query;
  for (const QueryParam& param : SplitQuery(QueryOf(target))) {
    std::string_view raw_name = param.name;
    std::string_view raw_value = param.value;
    std::optional<std::string> name = PercentDecode(raw_name);
    std::optional<std::string> value = PercentDecode(raw_value);
    std::string shown = name ? name->substr(0, 64) : std::string(raw_name.substr(0, 64));
    if (!name || !value) {
      *error = BadParameter(shown, "bad percent-encoding");
      return std::nullopt;
    }
    if (std::find(known.begin(), known.end(), *name) == known.end()) {
      std::string list;
      for (std::string_view k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      *error = BadParameter(shown, "unknown parameter; this resource takes " + list);
      return std::nullopt;
    }
    if (!query.values.emplace(*name, *value).second) {
      *error = BadParameter(shown, "given more than once");
      return std::nullopt;
    }
    query.raw.emplace_back(std::string(raw_name), std::string(raw_value));
  }
  return query;
}

std::optional<std::int64_t> ParseInt(std::string_view text) {
  std::int64_t value = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

std::optional<double> ParseDouble(std::string_view text) {
  double value = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() ||
      !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

// Digits at text[pos, pos + n) as a number, or -1.
int Digits(std::string_view text, std::size_t pos, std::size_t n) {
  if (pos + n > text.size()) return -1;
  int value = 0;
  for (std::size_t i = pos; i < pos + n; ++i) {
    if (text[i] < '0' || text[i] > '9') return -1;
    value = value * 10 + (text[i] - '0');
  }
  return value;
}

// Unix milliseconds, or RFC 3339 ("2026-12-12T05:20:33.120Z", "...T06:20:33+01:00"; a fraction
// beyond milliseconds is truncated).
std::optional<std::int64_t> ParseTime(std::string_view text) {
  if (!text.empty() && text.find_first_not_of("0123456789") == std::string_view::npos) {
    if (text.size() > 15) return std::nullopt;  // beyond year 33658: surely a mistake
    return ParseInt(text);
  }
  int year = Digits(text, 0, 4), month = Digits(text, 5, 2), day = Digits(text, 8, 2);
  int hour = Digits(text, 11, 2), minute = Digits(text, 14, 2), second = Digits(text, 17, 2);
  if (year < 0 || month < 0 || day < 0 || hour < 0 || minute < 0 || second < 0 || text[4] != '-' ||
      text[7] != '-' || (text[10] != 'T' && text[10] != 't') || text[13] != ':' ||
      text[16] != ':') {
    return std::nullopt;
  }
  std::chrono::year_month_day date{std::chrono::year(year),
                                   std::chrono::month(static_cast<unsigned>(month)),
                                   std::chrono::day(static_cast<unsigned>(day))};
  if (!date.ok() || hour > 23 || minute > 59 || second > 60) return std::nullopt;
  std::size_t pos = 19;
  std::int64_t millis = 0;
  if (pos < text.size() && text[pos] == '.') {
    std::size_t start = ++pos;
    int scale = 100;
    while (pos < text.size() && text[pos] >= '0' && text[pos] <= '9') {
      millis += scale * (text[pos] - '0');
      scale /= 10;
      ++pos;
    }
    if (pos == start) return std::nullopt;
  }
  std::int64_t offset_minutes = 0;
  std::string_view zone = text.substr(std::min(pos, text.size()));
  if (zone == "Z" || zone == "z") {
    // UTC
  } else if (zone.size() == 6 && (zone[0] == '+' || zone[0] == '-') && zone[3] == ':') {
    int oh = Digits(zone, 1, 2), om = Digits(zone, 4, 2);
    if (oh < 0 || om < 0 || oh > 23 || om > 59) return std::nullopt;
    offset_minutes = (zone[0] == '+' ? 1 : -1) * (oh * 60 + om);
  } else {
    return std::nullopt;
  }
  std::int64_t days = std::chrono::sys_days(date).time_since_epoch().count();
  std::int64_t seconds =
      days * 86400 + hour * 3600 + minute * 60 + std::min(second, 59) - offset_minutes * 60;
  return seconds * 1000 + millis;
}

constexpr std::string_view kTimeHelp =
    "must be Unix milliseconds or an RFC 3339 time such as 2026-12-12T05:20:33.120Z";

std::string_view FormatName(Format f) {
  switch (f) {
    case Format::kJson:
      return "json";
    case Format::kGeoJson:
      return "geojson";
    case Format::kCsv:
      return "csv";
    case Format::kNdjson:
      return "ndjson";
    case Format::kMot:
      return "mot";
  }
  return "";
}

std::optional<Format> ParseFormat(const Query& query, std::initializer_list<Format> allowed,
                                  Response* error) {
  auto it = query.values.find("format");
  if (it == query.values.end()) return Format::kJson;
  std::string names;
  std::size_t i = 0;
  for (Format f : allowed) {
    if (it->second == FormatName(f)) return f;
    names += (i == 0 ? "" : i + 1 == allowed.size() ? " or " : ", ") + std::string(FormatName(f));
    ++i;
  }
  *error = BadParameter("format", "must be " + names + ", not '" + it->second.substr(0, 32) + "'");
  return std::nullopt;
}

// fps (format=mot only; a number in (0, 1000]) and the frame origin `from`, which mot needs.
bool ParseMot(const Query& query, Format format, std::optional<std::int64_t> from, double* fps,
              Response* error) {
  auto it = query.values.find("fps");
  if (format != Format::kMot) {
    if (it != query.values.end()) {
      *error = BadParameter("fps", "applies to format=mot only");
      return false;
    }
    return true;
  }
  if (!from) {
    *error = BadParameter("from", "is needed by format=mot: frames are counted from it");
    return false;
  }
  *fps = kDefaultMotFps;
  if (it != query.values.end()) {
    std::optional<double> v = ParseDouble(it->second);
    if (!v || !(*v > 0) || *v > kMaxMotFps) {
      *error = BadParameter("fps", "must be a number of frames per second above 0, at most 1000");
      return false;
    }
    *fps = *v;
  }
  return true;
}

// from and to, checked alone and together.
bool ParseWindow(const Query& query, std::optional<std::int64_t>* from,
                 std::optional<std::int64_t>* to, Response* error) {
  for (auto [name, out] : {std::pair{"from", from}, std::pair{"to", to}}) {
    auto it = query.values.find(name);
    if (it == query.values.end()) continue;
    *out = ParseTime(it->second);
    if (!*out) {
      *error =
          BadParameter(name, std::string(kTimeHelp) + ", not '" + it->second.substr(0, 40) + "'");
      return false;
    }
  }
  if (*from && *to && **from > **to) {
    *error = BadParameter("from", "must not be after to");
    return false;
  }
  return true;
}

// bbox and camera, shared by the list and the bulk points.
bool ParseTrackFilters(const Query& query, std::optional<std::array<double, 4>>* bbox_out,
                       std::optional<std::int64_t>* camera_out, Response* error) {
  if (auto it = query.values.find("bbox"); it != query.values.end()) {
    std::array<double, 4> box{};
    std::string_view rest = it->second;
    bool ok = true;
    for (std::size_t i = 0; i < 4 && ok; ++i) {
      std::size_t comma = rest.find(',');
      if ((i < 3) == (comma == std::string_view::npos)) ok = false;
      std::optional<double> v = ParseDouble(rest.substr(0, comma));
      if (!v) ok = false;
      if (ok) box[i] = *v;
      rest = comma == std::string_view::npos ? "" : rest.substr(comma + 1);
    }
    if (!ok) {
      *error =
          BadParameter("bbox", "must be four finite numbers in metres: min_x,min_y,max_x,max_y");
      return false;
    }
    if (box[0] > box[2] || box[1] > box[3]) {
      *error = BadParameter("bbox", "min_x must not exceed max_x, nor min_y max_y");
      return false;
    }
    *bbox_out = box;
  }
  if (auto it = query.values.find("camera"); it != query.values.end()) {
    *camera_out = ParseId(it->second);
    if (!*camera_out) {
      *error = BadParameter("camera", "must be a camera id (a positive integer)");
      return false;
    }
  }
  return true;
}

std::optional<TrackQuery> ParseTrackQuery(const Query& query, Response* error) {
  TrackQuery q;
  if (!ParseWindow(query, &q.from_ms, &q.to_ms, error)) return std::nullopt;
  if (!ParseTrackFilters(query, &q.bbox, &q.camera, error)) return std::nullopt;
  if (auto it = query.values.find("limit"); it != query.values.end()) {
    std::optional<std::int64_t> limit = ParseInt(it->second);
    if (!limit || *limit < 1 || *limit > kMaxTrackPageSize) {
      *error = BadParameter("limit",
                            "must be an integer from 1 to " + std::to_string(kMaxTrackPageSize));
      return std::nullopt;
    }
    q.limit = static_cast<int>(*limit);
  }
  if (auto it = query.values.find("cursor"); it != query.values.end()) {
    if (!DecodeTrackCursor(it->second)) {
      *error = BadParameter("cursor",
                            "is not one this server gave; pass the next_cursor of a "
                            "previous page unchanged");
      return std::nullopt;
    }
    q.cursor = it->second;
  }
  return q;
}

// Shortest text that reads back as the same double.
std::string Number(double v) {
  char buffer[32];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), v);
  (void)ec;
  return std::string(buffer, end);
}

ordered_json SummaryJson(const TrackSummary& t) {
  return {
      {"id", t.id},
      {"start", FormatTimestamp(t.start_ms)},
      {"end", t.end_ms ? ordered_json(FormatTimestamp(*t.end_ms)) : ordered_json(nullptr)},
      {"last", FormatTimestamp(t.last_ms)},
      {"cameras", t.cameras},
      {"point_count", t.points},
      {"bbox", {t.bbox[0], t.bbox[1], t.bbox[2], t.bbox[3]}},
  };
}

ordered_json PointJson(const TrackSample& p) {
  return {
      {"t", FormatTimestamp(p.time_ms)},
      {"x", p.x_m},
      {"y", p.y_m},
      {"cov", {p.cov_xx, p.cov_xy, p.cov_yy}},
      {"height", p.height_m ? ordered_json(*p.height_m) : ordered_json(nullptr)},
      {"cameras", p.cameras},
  };
}

ordered_json Feature(const TrackDetail& d) {
  ordered_json geometry = nullptr;  // no point in the window: a Feature without geometry
  if (d.points.size() == 1) {
    geometry = {{"type", "Point"}, {"coordinates", {d.points[0].x_m, d.points[0].y_m}}};
  } else if (d.points.size() > 1) {
    ordered_json coordinates = ordered_json::array();
    for (const TrackSample& p : d.points) coordinates.push_back({p.x_m, p.y_m});
    geometry = {{"type", "LineString"}, {"coordinates", std::move(coordinates)}};
  }
  ordered_json properties = SummaryJson(d.track);
  ordered_json times = ordered_json::array();
  for (const TrackSample& p : d.points) times.push_back(FormatTimestamp(p.time_ms));
  properties["times"] = std::move(times);
  properties["truncated"] = d.truncated;
  return {{"type", "Feature"},
          {"id", d.track.id},
          {"geometry", std::move(geometry)},
          {"properties", std::move(properties)}};
}

ordered_json FeatureCollection(const std::vector<TrackDetail>& tracks) {
  ordered_json features = ordered_json::array();
  for (const TrackDetail& d : tracks) features.push_back(Feature(d));
  return {{"type", "FeatureCollection"},
          {"campos:frame",
           {{"crs", "site world frame"},
            {"units", "m"},
            {"description",
             "coordinates are x, y in metres in the site's world frame, not WGS84 longitude and "
             "latitude (RFC 7946 section 4: another CRS by prior agreement)"}}},
          {"features", std::move(features)}};
}

constexpr std::string_view kCsvHeader = "track_id,t_ms,x,y,cov_xx,cov_xy,cov_yy,height,cameras\r\n";

void AppendCsv(const TrackDetail& d, std::string* out) {
  for (const TrackSample& p : d.points) {
    std::string cameras;
    for (std::int64_t c : p.cameras) cameras += (cameras.empty() ? "" : ",") + std::to_string(c);
    // A list of several cameras holds commas: quoted (RFC 4180).
    if (p.cameras.size() > 1) cameras = "\"" + cameras + "\"";
    *out += std::to_string(d.track.id) + "," + std::to_string(p.time_ms) + "," + Number(p.x_m) +
            "," + Number(p.y_m) + "," + Number(p.cov_xx) + "," + Number(p.cov_xy) + "," +
            Number(p.cov_yy) + "," + (p.height_m ? Number(*p.height_m) : std::string()) + "," +
            cameras + "\r\n";
  }
}

// Metres to the millimetre: the bulk points' JSON (positions are good to centimetres at best).
std::string Millimetres(double v) { return Number(std::round(v * 1000) / 1000); }

constexpr std::string_view kMotContentType = "text/csv; charset=utf-8; header=absent";

// MOTChallenge rows of one track's points (see the file comment); a point in the frame of the
// row before (`*last_frame`) is left out.
void AppendMot(std::int64_t id, const std::vector<TrackSample>& points, std::int64_t from_ms,
               double fps, std::optional<std::int64_t>* last_frame, std::string* out) {
  for (const TrackSample& p : points) {
    auto frame = static_cast<std::int64_t>(
                     std::floor(static_cast<double>(p.time_ms - from_ms) * fps / 1000.0)) +
                 1;
    if (*last_frame && **last_frame == frame) continue;
    *last_frame = frame;
    *out += std::to_string(frame) + "," + std::to_string(id) + ",-1,-1,-1,-1,1," + Number(p.x_m) +
            "," + Number(p.y_m) + ",0\n";
  }
}

// How a list or a track is exported as MOT: the origin and rate of its frames.
struct MotFrames {
  std::int64_t from_ms = 0;
  double fps = kDefaultMotFps;
};

Response Answer(Format format, const ordered_json& json, const std::vector<TrackDetail>& details,
                const MotFrames& mot = {}) {
  Response r;
  switch (format) {
    case Format::kJson:
      return JsonResponse(200, json);
    case Format::kGeoJson:
      r = JsonResponse(200, FeatureCollection(details));
      r.content_type = "application/geo+json";
      return r;
    case Format::kCsv:
      r.content_type = "text/csv; charset=utf-8; header=present";
      r.body = std::string(kCsvHeader);
      for (const TrackDetail& d : details) AppendCsv(d, &r.body);
      return r;
    case Format::kMot:
      r.content_type = std::string(kMotContentType);
      for (const TrackDetail& d : details) {
        std::optional<std::int64_t> last_frame;
        AppendMot(d.track.id, d.points, mot.from_ms, mot.fps, &last_frame, &r.body);
      }
      return r;
    case Format::kNdjson:
      break;  // (the bulk points only)
  }
  return r;
}

// The bulk query's parameters (see the points route in AddTrackRoutes).
struct PointsRequest {
  PointsQuery query;
  Format format = Format::kJson;
  double fps = kDefaultMotFps;
};

std::optional<PointsRequest> ParsePointsRequest(const Query& query, Response* error) {
  PointsRequest r;
  std::optional<Format> format =
      ParseFormat(query, {Format::kJson, Format::kNdjson, Format::kCsv, Format::kMot}, error);
  if (!format) return std::nullopt;
  r.format = *format;
  std::optional<std::int64_t> from, to;
  if (!ParseWindow(query, &from, &to, error)) return std::nullopt;
  for (auto [name, value] : {std::pair{"from", &from}, std::pair{"to", &to}}) {
    if (!*value) {
      *error = BadParameter(name, "is required: the window of a bulk query has both ends");
      return std::nullopt;
    }
  }
  r.query.from_ms = *from;
  r.query.to_ms = *to;
  if (!ParseTrackFilters(query, &r.query.bbox, &r.query.camera, error)) return std::nullopt;
  if (!ParseMot(query, r.format, from, &r.fps, error)) return std::nullopt;
  // The default step: about kDefaultBucketsPerWindow buckets over the window (1 h: 1 s; 24 h:
  // 24 s); for MOT, one frame (a row per frame and track).
  r.query.step_ms = r.format == Format::kMot ? static_cast<std::int64_t>(std::floor(1000.0 / r.fps))
                                             : (*to - *from) / kDefaultBucketsPerWindow;
  if (auto it = query.values.find("step_ms"); it != query.values.end()) {
    std::optional<std::int64_t> step = ParseInt(it->second);
    if (!step || *step < 0 || *step > 366LL * 86'400'000) {
      *error = BadParameter("step_ms",
                            "must be an integer of milliseconds from 0 (every point) to "
                            "31622400000 (366 days)");
      return std::nullopt;
    }
    r.query.step_ms = *step;
  }
  if (auto it = query.values.find("limit"); it != query.values.end()) {
    std::optional<std::int64_t> limit = ParseInt(it->second);
    if (!limit || *limit < 1 || *limit > kMaxPointsPageSize) {
      *error = BadParameter(
          "limit", "must be an integer of points from 1 to " + std::to_string(kMaxPointsPageSize));
      return std::nullopt;
    }
    r.query.limit = static_cast<int>(*limit);
  }
  if (auto it = query.values.find("cursor"); it != query.values.end()) {
    if (!DecodePointsCursor(it->second)) {
      *error = BadParameter("cursor",
                            "is not one this server gave; pass the next_cursor of a "
                            "previous page unchanged");
      return std::nullopt;
    }
    r.query.cursor = it->second;
  }
  return r;
}

// One track of a points page as JSON: its summary (times in Unix ms) and its points as columns.
void AppendTrackPointsJson(const TrackPoints& tp, std::string* out) {
  const TrackSummary& t = tp.track;
  *out += "{\"id\":" + std::to_string(t.id) + ",\"start_ms\":" + std::to_string(t.start_ms) +
          ",\"end_ms\":" + (t.end_ms ? std::to_string(*t.end_ms) : std::string("null")) +
          ",\"last_ms\":" + std::to_string(t.last_ms) +
          ",\"point_count\":" + std::to_string(t.points) + ",\"cameras\":[";
  for (std::size_t i = 0; i < t.cameras.size(); ++i) {
    *out += (i ? "," : "") + std::to_string(t.cameras[i]);
  }
  const std::int64_t t0 = tp.points.front().time_ms;
  *out += "],\"t0_ms\":" + std::to_string(t0) + ",\"dt_ms\":[";
  for (std::size_t i = 0; i < tp.points.size(); ++i) {
    *out += (i ? "," : "") + std::to_string(tp.points[i].time_ms - t0);
  }
  *out += "],\"x\":[";
  for (std::size_t i = 0; i < tp.points.size(); ++i) {
    *out += (i ? "," : "") + Millimetres(tp.points[i].x_m);
  }
  *out += "],\"y\":[";
  for (std::size_t i = 0; i < tp.points.size(); ++i) {
    *out += (i ? "," : "") + Millimetres(tp.points[i].y_m);
  }
  *out += "]}";
}

Response PointsAnswer(const PointsRequest& request, const PointsPage& page) {
  Response r;
  switch (request.format) {
    case Format::kJson: {
      r.content_type = "application/json";
      r.body = "{\"from_ms\":" + std::to_string(request.query.from_ms) +
               ",\"to_ms\":" + std::to_string(request.query.to_ms) +
               ",\"step_ms\":" + std::to_string(request.query.step_ms) +
               ",\"points\":" + std::to_string(page.points) + ",\"tracks\":[";
      for (std::size_t i = 0; i < page.tracks.size(); ++i) {
        if (i) r.body += ",";
        AppendTrackPointsJson(page.tracks[i], &r.body);
      }
      r.body += "],\"next_cursor\":" +
                (page.next_cursor ? "\"" + *page.next_cursor + "\"" : std::string("null")) + "}";
      return r;
    }
    case Format::kNdjson:
      r.content_type = "application/x-ndjson";
      for (const TrackPoints& tp : page.tracks) {
        AppendTrackPointsJson(tp, &r.body);
        r.body += "\n";
      }
      return r;
    case Format::kCsv:
      r.content_type = "text/csv; charset=utf-8; header=present";
      r.body = std::string(kCsvHeader);
      for (const TrackPoints& tp : page.tracks) {
        TrackDetail d;
        d.track.id = tp.track.id;
        d.points = tp.points;
        AppendCsv(d, &r.body);
      }
      return r;
    case Format::kMot: {
      r.content_type = std::string(kMotContentType);
      // A track cut by the page boundary: its row in the cursor's frame was on the page before.
      std::optional<PointsCursor> cursor;
      if (request.query.cursor) cursor = DecodePointsCursor(*request.query.cursor);
      for (const TrackPoints& tp : page.tracks) {
        std::optional<std::int64_t> last_frame;
        if (cursor && cursor->track_id == tp.track.id) {
          last_frame = static_cast<std::int64_t>(
                           std::floor(static_cast<double>(cursor->time_ms - request.query.from_ms) *
                                      request.fps / 1000.0)) +
                       1;
        }
        AppendMot(tp.track.id, tp.points, request.query.from_ms, request.fps, &last_frame, &r.body);
      }
      return r;
    }
    case Format::kGeoJson:
      break;
  }
  return r;
}

// The Link header of the next page (RFC 8288): the same query with the next cursor.
void AddNextLink(const std::string& path, const Query& query, const std::string& next_cursor,
                 Response* response) {
  std::string link = path + "?";
  for (const auto& [name, value] : query.raw) {
    if (name != "cursor") link += name + "=" + value + "&";
  }
  link += "cursor=" + next_cursor;
  response->headers.emplace_back("Link", "<" + link + ">; rel=\"next\"");
}

}  // namespace

void AddTrackRoutes(Router* router, const ApiServices& services) {
  TrackRepository* tracks = services.tracks;
  if (tracks == nullptr) return;
  const std::string collection = std::string(kApiPrefix) + "/tracks";

  // Before /tracks/{id}, which would take "points" for an id (routes match in order).
  const std::string points_path = collection + "/points";
  router->Add("GET", points_path, [tracks, points_path](const Request& request, const PathParams&) {
    Response error;
    std::optional<Query> query = ParseQuery(
        request.target,
        {"from", "to", "bbox", "camera", "step_ms", "limit", "cursor", "format", "fps"}, &error);
    if (!query) return error;
    std::optional<PointsRequest> points_request = ParsePointsRequest(*query, &error);
    if (!points_request) return error;
    engine::Result<PointsPage> page = tracks->Points(points_request->query);
    if (!page.ok()) return ProblemFromStatus(page.status());
    Response response = PointsAnswer(*points_request, *page);
    if (page->next_cursor) AddNextLink(points_path, *query, *page->next_cursor, &response);
    return response;
  });

  router->Add("GET", collection, [tracks, collection](const Request& request, const PathParams&) {
    Response error;
    std::optional<Query> query =
        ParseQuery(request.target,
                   {"from", "to", "bbox", "camera", "limit", "cursor", "format", "fps"}, &error);
    if (!query) return error;
    std::optional<Format> format = ParseFormat(*query, kTrackFormats, &error);
    if (!format) return error;
    std::optional<TrackQuery> track_query = ParseTrackQuery(*query, &error);
    if (!track_query) return error;
    MotFrames mot;
    if (!ParseMot(*query, *format, track_query->from_ms, &mot.fps, &error)) return error;
    mot.from_ms = track_query->from_ms.value_or(0);
    engine::Result<TrackPage> page = tracks->List(*track_query);
    if (!page.ok()) return ProblemFromStatus(page.status());

    std::vector<TrackDetail> details;
    ordered_json body;
    if (*format == Format::kJson) {
      ordered_json items = ordered_json::array();
      for (const TrackSummary& t : page->tracks) items.push_back(SummaryJson(t));
      body = {{"tracks", std::move(items)},
              {"next_cursor",
               page->next_cursor ? ordered_json(*page->next_cursor) : ordered_json(nullptr)}};
    } else {
      for (const TrackSummary& t : page->tracks) {
        engine::Result<TrackDetail> d =
            tracks->Get(t.id, track_query->from_ms, track_query->to_ms, kExportPointsPerTrack);
        if (d.ok()) {
          details.push_back(std::move(d).value());
        } else if (d.status().code() != engine::StatusCode::kNotFound) {
          return ProblemFromStatus(d.status());  // (a track removed meanwhile is left out)
        }
      }
    }
    Response response = Answer(*format, body, details, mot);
    if (page->next_cursor) AddNextLink(collection, *query, *page->next_cursor, &response);
    return response;
  });

  router->Add(
      "GET", collection + "/{id}", [tracks](const Request& request, const PathParams& params) {
        std::optional<std::int64_t> id = ParseId(params.Get("id"));
        if (!id) {
          return Problem(ProblemKind::kNotFound,
                         "no track with id " + std::string(params.Get("id").substr(0, 32)));
        }
        Response error;
        std::optional<Query> query =
            ParseQuery(request.target, {"from", "to", "max_points", "format", "fps"}, &error);
        if (!query) return error;
        std::optional<Format> format = ParseFormat(*query, kTrackFormats, &error);
        if (!format) return error;
        std::optional<std::int64_t> from, to;
        if (!ParseWindow(*query, &from, &to, &error)) return error;
        MotFrames mot;
        if (!ParseMot(*query, *format, from, &mot.fps, &error)) return error;
        mot.from_ms = from.value_or(0);
        int max_points = kDefaultMaxPoints;
        if (auto it = query->values.find("max_points"); it != query->values.end()) {
          std::optional<std::int64_t> n = ParseInt(it->second);
          if (!n || *n < 1 || *n > kMaxMaxPoints) {
            return BadParameter("max_points",
                                "must be an integer from 1 to " + std::to_string(kMaxMaxPoints));
          }
          max_points = static_cast<int>(*n);
        }
        engine::Result<TrackDetail> detail = tracks->Get(*id, from, to, max_points);
        if (!detail.ok()) return ProblemFromStatus(detail.status());
        ordered_json body;
        if (*format == Format::kJson) {
          body = SummaryJson(detail->track);
          ordered_json points = ordered_json::array();
          for (const TrackSample& p : detail->points) points.push_back(PointJson(p));
          body["points"] = std::move(points);
          body["truncated"] = detail->truncated;
        }
        return Answer(*format, body, {*detail}, mot);
      });
}

}  // namespace campos::api
