#include "api/track_query.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>

#include "api/problem.hpp"

namespace campos::api {
namespace {

// The bulk query's default decimation: about this many buckets across the window.
constexpr std::int64_t kDefaultBucketsPerWindow = 3600;
constexpr double kMaxMotFps = 1000;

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

std::string_view FormatName(TrackFormat f) {
  switch (f) {
    case TrackFormat::kJson:
      return "json";
    case TrackFormat::kGeoJson:
      return "geojson";
    case TrackFormat::kCsv:
      return "csv";
    case TrackFormat::kNdjson:
      return "ndjson";
    case TrackFormat::kMot:
      return "mot";
  }
  return "";
}

// class=person,car: names of engine::ClassName, separated by commas; ascending and unique.
bool ParseClasses(const TrackParams& query, std::optional<ClassFilter>* out, Response* error) {
  auto it = query.values.find("class");
  if (it == query.values.end()) return true;
  std::string names;
  for (int c = 0; c < engine::kObjectClassCount; ++c) {
    names += (c == 0                               ? ""
              : c + 1 == engine::kObjectClassCount ? " or "
                                                   : ", ") +
             std::string(engine::ClassName(static_cast<engine::ObjectClass>(c)));
  }
  ClassFilter classes;
  std::string_view rest = it->second;
  while (true) {
    const std::size_t comma = rest.find(',');
    const std::string_view name = rest.substr(0, comma);
    std::optional<engine::ObjectClass> cls = engine::ParseClass(name);
    if (!cls) {
      *error = BadParameter("class", "'" + std::string(name.substr(0, 32)) +
                                         "' is not a class: classes are " + names +
                                         ", several separated by commas");
      return false;
    }
    classes.push_back(*cls);
    if (comma == std::string_view::npos) break;
    rest = rest.substr(comma + 1);
  }
  std::sort(classes.begin(), classes.end());
  classes.erase(std::unique(classes.begin(), classes.end()), classes.end());
  *out = std::move(classes);
  return true;
}

// bbox, camera and class, shared by the list and the bulk points.
bool ParseTrackFilters(const TrackParams& query, std::optional<std::array<double, 4>>* bbox_out,
                       std::optional<std::int64_t>* camera_out,
                       std::optional<ClassFilter>* classes_out, Response* error) {
  if (!ParseClasses(query, classes_out, error)) return false;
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

}  // namespace

Response BadParameter(std::string name, std::string detail) {
  std::string message = "query parameter '" + name + "': " + detail;
  return Problem(ProblemKind::kBadRequest, message, {{std::move(name), std::move(detail)}});
}

// Splits and decodes the query; refuses unknown, repeated and undecodable parameters (a typo
// such as "form=" must not silently widen the answer).
std::optional<TrackParams> ParseTrackParams(std::string_view target,
                                            std::initializer_list<std::string_view> known,
                                            Response* error) {
  TrackParams query;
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

std::optional<TrackFormat> ParseFormat(const TrackParams& query,
                                       std::initializer_list<TrackFormat> allowed,
                                       Response* error) {
  auto it = query.values.find("format");
  if (it == query.values.end()) return TrackFormat::kJson;
  std::string names;
  std::size_t i = 0;
  for (TrackFormat f : allowed) {
    if (it->second == FormatName(f)) return f;
    names += (i == 0 ? "" : i + 1 == allowed.size() ? " or " : ", ") + std::string(FormatName(f));
    ++i;
  }
  *error = BadParameter("format", "must be " + names + ", not '" + it->second.substr(0, 32) + "'");
  return std::nullopt;
}

// fps (format=mot only; a number in (0, 1000]) and the frame origin `from`, which mot needs.
bool ParseMot(const TrackParams& query, TrackFormat format, std::optional<std::int64_t> from,
              double* fps, Response* error) {
  auto it = query.values.find("fps");
  if (format != TrackFormat::kMot) {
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
bool ParseWindow(const TrackParams& query, std::optional<std::int64_t>* from,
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

std::optional<TrackQuery> ParseTrackQuery(const TrackParams& query, Response* error) {
  TrackQuery q;
  if (!ParseWindow(query, &q.from_ms, &q.to_ms, error)) return std::nullopt;
  if (!ParseTrackFilters(query, &q.bbox, &q.camera, &q.classes, error)) return std::nullopt;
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

std::optional<PointsRequest> ParsePointsRequest(const TrackParams& query, Response* error) {
  PointsRequest r;
  std::optional<TrackFormat> format = ParseFormat(
      query, {TrackFormat::kJson, TrackFormat::kNdjson, TrackFormat::kCsv, TrackFormat::kMot},
      error);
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
  if (!ParseTrackFilters(query, &r.query.bbox, &r.query.camera, &r.query.classes, error)) {
    return std::nullopt;
  }
  if (!ParseMot(query, r.format, from, &r.fps, error)) return std::nullopt;
  // The default step: about kDefaultBucketsPerWindow buckets over the window (1 h: 1 s; 24 h:
  // 24 s); for MOT, one frame (a row per frame and track).
  r.query.step_ms = r.format == TrackFormat::kMot
                        ? static_cast<std::int64_t>(std::floor(1000.0 / r.fps))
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

}  // namespace campos::api
