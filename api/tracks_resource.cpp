// /api/v1/tracks, /api/v1/tracks/{id} and /api/v1/tracks/points: stored world tracks and their
// points, as JSON, GeoJSON, CSV, NDJSON (the bulk points) or MOTChallenge rows. Query
// parameters are parsed and checked at the door (track_query.hpp); a bad one is a 400 problem
// naming it.
//
// MOTChallenge rows (format=mot) are "frame,id,bb_left,bb_top,bb_width,bb_height,conf,x,y,z,class"
// in world coordinates: frame = floor((t_ms - from) * fps / 1000) + 1 (1-based, frames of `fps`
// per second counted from the query's `from`), id = the world track id, the four box columns -1
// (no image box: these are fused world positions), conf 1, x and y the world position in metres,
// z 0 (the position is on the ground plane), class the track's class name ("person", "unknown").
// A track has at most one row per frame (the first). The class comes last, after the ten
// columns of MOTChallenge's results with world coordinates, so that readers of those (which read
// columns by position and ignore the rest) read these files unchanged.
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
#include "api/track_query.hpp"
#include "api/track_repository.hpp"

namespace campos::api {
namespace {

using nlohmann::ordered_json;

// Points per track a list export (GeoJSON, CSV) carries; GET /tracks/{id} reads more.
constexpr int kExportPointsPerTrack = 10000;
constexpr int kDefaultMaxPoints = 10000;
constexpr int kMaxMaxPoints = 100000;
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
      {"class", engine::ClassName(t.cls)},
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

// class: the track's (TrackSummary::cls), on each of its rows.
constexpr std::string_view kCsvHeader =
    "track_id,t_ms,x,y,cov_xx,cov_xy,cov_yy,height,cameras,class\r\n";

void AppendCsv(const TrackDetail& d, std::string* out) {
  const std::string cls(engine::ClassName(d.track.cls));
  for (const TrackSample& p : d.points) {
    std::string cameras;
    for (std::int64_t c : p.cameras) cameras += (cameras.empty() ? "" : ",") + std::to_string(c);
    // A list of several cameras holds commas: quoted (RFC 4180).
    if (p.cameras.size() > 1) cameras = "\"" + cameras + "\"";
    *out += std::to_string(d.track.id) + "," + std::to_string(p.time_ms) + "," + Number(p.x_m) +
            "," + Number(p.y_m) + "," + Number(p.cov_xx) + "," + Number(p.cov_xy) + "," +
            Number(p.cov_yy) + "," + (p.height_m ? Number(*p.height_m) : std::string()) + "," +
            cameras + "," + cls + "\r\n";
  }
}

// Metres to the millimetre: the bulk points' JSON (positions are good to centimetres at best).
std::string Millimetres(double v) { return Number(std::round(v * 1000) / 1000); }

constexpr std::string_view kMotContentType = "text/csv; charset=utf-8; header=absent";

// MOTChallenge rows of one track's points (see the file comment); a point in the frame of the
// row before (`*last_frame`) is left out.
void AppendMot(const TrackSummary& track, const std::vector<TrackSample>& points,
               std::int64_t from_ms, double fps, std::optional<std::int64_t>* last_frame,
               std::string* out) {
  const std::string id = std::to_string(track.id);
  const std::string cls(engine::ClassName(track.cls));
  for (const TrackSample& p : points) {
    auto frame = static_cast<std::int64_t>(
                     std::floor(static_cast<double>(p.time_ms - from_ms) * fps / 1000.0)) +
                 1;
    if (*last_frame && **last_frame == frame) continue;
    *last_frame = frame;
    *out += std::to_string(frame) + "," + id + ",-1,-1,-1,-1,1," + Number(p.x_m) + "," +
            Number(p.y_m) + ",0," + cls + "\n";
  }
}

// How a list or a track is exported as MOT: the origin and rate of its frames.
struct MotFrames {
  std::int64_t from_ms = 0;
  double fps = kDefaultMotFps;
};

Response Answer(TrackFormat format, const ordered_json& json,
                const std::vector<TrackDetail>& details, const MotFrames& mot = {}) {
  Response r;
  switch (format) {
    case TrackFormat::kJson:
      return JsonResponse(200, json);
    case TrackFormat::kGeoJson:
      r = JsonResponse(200, FeatureCollection(details));
      r.content_type = "application/geo+json";
      return r;
    case TrackFormat::kCsv:
      r.content_type = "text/csv; charset=utf-8; header=present";
      r.body = std::string(kCsvHeader);
      for (const TrackDetail& d : details) AppendCsv(d, &r.body);
      return r;
    case TrackFormat::kMot:
      r.content_type = std::string(kMotContentType);
      for (const TrackDetail& d : details) {
        std::optional<std::int64_t> last_frame;
        AppendMot(d.track, d.points, mot.from_ms, mot.fps, &last_frame, &r.body);
      }
      return r;
    case TrackFormat::kNdjson:
      break;  // (the bulk points only)
  }
  return r;
}

// The bulk query's parameters (see the points route in AddTrackRoutes).

// One track of a points page as JSON: its summary (times in Unix ms) and its points as columns.
void AppendTrackPointsJson(const TrackPoints& tp, std::string* out) {
  const TrackSummary& t = tp.track;
  *out += "{\"id\":" + std::to_string(t.id) + ",\"start_ms\":" + std::to_string(t.start_ms) +
          ",\"end_ms\":" + (t.end_ms ? std::to_string(*t.end_ms) : std::string("null")) +
          ",\"last_ms\":" + std::to_string(t.last_ms) +
          ",\"point_count\":" + std::to_string(t.points) + ",\"class\":\"" +
          std::string(engine::ClassName(t.cls)) + "\",\"cameras\":[";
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
    case TrackFormat::kJson: {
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
    case TrackFormat::kNdjson:
      r.content_type = "application/x-ndjson";
      for (const TrackPoints& tp : page.tracks) {
        AppendTrackPointsJson(tp, &r.body);
        r.body += "\n";
      }
      return r;
    case TrackFormat::kCsv:
      r.content_type = "text/csv; charset=utf-8; header=present";
      r.body = std::string(kCsvHeader);
      for (const TrackPoints& tp : page.tracks) {
        TrackDetail d;
        d.track.id = tp.track.id;
        d.track.cls = tp.track.cls;
        d.points = tp.points;
        AppendCsv(d, &r.body);
      }
      return r;
    case TrackFormat::kMot: {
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
        AppendMot(tp.track, tp.points, request.query.from_ms, request.fps, &last_frame, &r.body);
      }
      return r;
    }
    case TrackFormat::kGeoJson:
      break;
  }
  return r;
}

// The Link header of the next page (RFC 8288): the same query with the next cursor.
void AddNextLink(const std::string& path, const TrackParams& query, const std::string& next_cursor,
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
    std::optional<TrackParams> query = ParseTrackParams(
        request.target,
        {"from", "to", "bbox", "camera", "class", "step_ms", "limit", "cursor", "format", "fps"},
        &error);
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
    std::optional<TrackParams> query = ParseTrackParams(
        request.target,
        {"from", "to", "bbox", "camera", "class", "limit", "cursor", "format", "fps"}, &error);
    if (!query) return error;
    std::optional<TrackFormat> format = ParseFormat(*query, kTrackFormats, &error);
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
    if (*format == TrackFormat::kJson) {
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
        std::optional<TrackParams> query =
            ParseTrackParams(request.target, {"from", "to", "max_points", "format", "fps"}, &error);
        if (!query) return error;
        std::optional<TrackFormat> format = ParseFormat(*query, kTrackFormats, &error);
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
        if (*format == TrackFormat::kJson) {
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
