// GET /api/v1/openapi.json: the OpenAPI 3.1 description of every endpoint. A test checks that its
// paths and methods are exactly the router's, that each operation's security is its route's
// Access, and that answers match the schemas named here.
// The file is longer than most: the document is one JSON text, kept whole so that it reads (and
// diffs) as the document a client gets, with one shorthand ("x-errors", below) for the error
// answers operations share.
#include <algorithm>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/stream_messages.hpp"
#include "engine/version.hpp"

namespace campos::api {
namespace {

constexpr const char* kDocument = R"json(
{
  "openapi": "3.1.0",
  "info": {
    "title": "campos",
    "summary": "Camera positioning service",
    "description": "Registers cameras and serves their state. Errors are RFC 9457 problem details (application/problem+json). Roles: when the server has tokens (--api-token, the operator's, and --viewer-token), every request but /healthz and /readyz needs one as `Authorization: Bearer <token>` (the stream and the live MJPEG also take `?token=`). The viewer's token may call every operation whose `x-role` is `viewer` or `viewer-or-query` (the reads, the stream, snapshots, live views); the operator's every operation (`x-role` `operator`: the writes and the audit log). No token or a wrong one gets 401; the viewer's token on an operator's operation gets 403. Without tokens every client is an operator. Every mutating request is kept in the audit log (GET /api/v1/audit). Every answer can also be 429 (TooManyRequests: the client is over its request rate, --rate-limit per client address; wait the Retry-After seconds) and 503 when the server has --max-connections open.",
    "license": {"name": "see the repository"}
  },
  "servers": [{"url": "/"}],
  "paths": {
    "/healthz": {
      "get": {
        "summary": "Liveness: the process answers",
        "operationId": "getHealth",
        "x-role": "open",
        "tags": ["health"],
        "responses": {
          "200": {"description": "Alive", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Health"}}}}
        }
      }
    },
    "/readyz": {
      "get": {
        "summary": "Readiness: the database is open and migrated",
        "operationId": "getReadiness",
        "x-role": "open",
        "tags": ["health"],
        "responses": {
          "200": {"description": "Ready", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Readiness"}}}},
          "x-errors": [503]
        }
      }
    },
    "/metrics": {
      "get": {
        "summary": "Prometheus metrics: per camera fps, drops, processing and latency, reconnects, stream failures by class (campos_camera_stream_failures_total{camera,name,reason}); fusion; WebSocket clients and drops; database writes",
        "operationId": "getMetrics",
        "tags": ["health"],
        "responses": {
          "200": {"description": "The text exposition format, version 0.0.4", "content": {"text/plain": {"schema": {"type": "string"}}}}
        }
      }
    },
    "/api/v1/site": {
      "get": {
        "summary": "The site the map draws: its named areas (outlines in the world frame), the floor plan's placement, and the rule the cameras' footprints follow",
        "operationId": "getSite",
        "tags": ["site"],
        "responses": {"200": {"description": "The site; no areas and a null plan until one is set", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Site"}}}}}
      },
      "put": {
        "summary": "Replace the site's areas (the plan stays)",
        "operationId": "putSite",
        "tags": ["site"],
        "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/SiteAreas"}}}},
        "responses": {
          "200": {"description": "Stored", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Site"}}}},
          "x-errors": [400, 413, 415]
        }
      }
    },
    "/api/v1/site/plan.png": {
      "get": {
        "summary": "The site's floor-plan image (placed as GET /api/v1/site's plan says)",
        "operationId": "getSitePlan",
        "x-role": "viewer-or-query",
        "tags": ["site"],
        "parameters": [
          {"name": "token", "in": "query", "required": false, "description": "The viewer's or the operator's token, for an <img>, which sends no header", "schema": {"type": "string"}}
        ],
        "responses": {
          "200": {"description": "The plan", "content": {"image/png": {"schema": {"type": "string", "contentEncoding": "binary"}}}},
          "x-errors": [404]
        }
      }
    },
    "/api/v1/openapi.json": {
      "get": {
        "summary": "This document",
        "operationId": "getOpenApi",
        "tags": ["meta"],
        "responses": {"200": {"description": "The OpenAPI 3.1 document", "content": {"application/json": {"schema": {"type": "object"}}}}}
      }
    },
    "/api/v1/session": {
      "get": {
        "summary": "Who the caller is: the role of its token, whether the server needs tokens, the map's tiles",
        "description": "The dashboard asks this first: it shows its role and hides what the role cannot do, and draws the street map from `map_tiles` (the only tile host its Content-Security-Policy allows).",
        "operationId": "getSession",
        "tags": ["health"],
        "responses": {
          "200": {"description": "The session", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Session"}}}}
        }
      }
    },
    "/api/v1/audit": {
      "get": {
        "summary": "The audit log: every mutating request, allowed or not, oldest first",
        "description": "Each entry says when (`time`), who (`role`: none, viewer or operator; `client`: the peer's address), what (`method`, `target` with tokens redacted, `summary`: the body compacted, with URL passwords and fields named like a secret masked, cut at 512 bytes) and how it ended (`status`; `detail`: the problem's detail when it failed). The store keeps the newest 200000 entries. Pages follow `next_cursor` (also a Link header).",
        "operationId": "getAudit",
        "x-role": "operator",
        "tags": ["health"],
        "parameters": [
          {"name": "from", "in": "query", "required": false, "description": "Entries at or after this time: RFC 3339 or Unix ms", "schema": {"type": "string"}},
          {"name": "to", "in": "query", "required": false, "description": "Entries at or before this time: RFC 3339 or Unix ms", "schema": {"type": "string"}},
          {"name": "limit", "in": "query", "required": false, "schema": {"type": "integer", "minimum": 1, "maximum": 1000, "default": 100}},
          {"name": "cursor", "in": "query", "required": false, "description": "The next_cursor of the page before", "schema": {"type": "string"}}
        ],
        "responses": {
          "200": {"description": "A page of entries", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/AuditPage"}}}},
          "x-errors": [400]
        }
      }
    },
    "/api/v1/stream": {
      "get": {
        "summary": "Live world positions, camera states and track ends over a WebSocket",
        "description": "Connect with a WebSocket (GET with `Upgrade: websocket`, RFC 6455). The server sends JSON text messages, each with `type` and `time` (Unix ms, UTC): `positions` (StreamPositions, at the service's rate), `camera` (StreamCamera, each camera's state first, then on every change), `track_end` (StreamTrackEnd), and answers to the client's `subscribe` (StreamSubscribe) with `subscribed` (StreamSubscribed) or `error` (StreamError, the old filter stays). A client that falls behind gets only the newest positions; one that stays behind is closed with 1008 `too slow`; on shutdown the server closes with 1001. The server pings an idle client and closes a connection that does not answer. Client messages are limited to 4096 bytes. When the server has tokens the stream needs the viewer's or the operator's, as `Authorization: Bearer <token>` or `?token=` (browsers cannot set headers on a WebSocket).",
        "operationId": "openStream",
        "x-role": "viewer-or-query",
        "tags": ["stream"],
        "parameters": [
          {"name": "camera", "in": "query", "required": false, "description": "Only targets seen by one of these cameras (and only their camera messages): ids separated by commas; repeatable", "schema": {"type": "string", "pattern": "^[0-9]+(,[0-9]+)*$"}, "example": "1,3"},
          {"name": "bbox", "in": "query", "required": false, "description": "Only targets inside min_x,min_y,max_x,max_y (metres, world frame, edges included)", "schema": {"type": "string"}, "example": "0,0,10,5"},
          {"name": "token", "in": "query", "required": false, "description": "The viewer's or the operator's token, for clients that cannot set headers", "schema": {"type": "string"}}
        ],
        "responses": {
          "101": {"description": "Switching protocols: the WebSocket is open; messages are StreamMessage", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/StreamMessage"}}}},
          "x-errors": [400]
        }
      }
    },
    "/api/v1/cameras": {
      "get": {
        "summary": "List cameras",
        "operationId": "listCameras",
        "tags": ["cameras"],
        "parameters": [
          {"name": "If-None-Match", "in": "header", "description": "The ETag of a list the client holds: 304 while no camera has changed since", "schema": {"type": "string"}}
        ],
        "responses": {
          "200": {
            "description": "Every camera, by id",
            "headers": {"ETag": {"description": "A weak entity tag that changes with any camera", "schema": {"type": "string"}}},
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/CameraList"}}}
          },
          "304": {"description": "Not modified: the list matching If-None-Match is still current"}
        }
      },
      "post": {
        "summary": "Register a camera",
        "operationId": "createCamera",
        "tags": ["cameras"],
        "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/CameraCreate"}}}},
        "responses": {
          "201": {
            "description": "Created",
            "headers": {"Location": {"description": "The new camera's URL", "schema": {"type": "string"}}},
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Camera"}}}
          },
          "400": {"$ref": "#/components/responses/CameraBadRequest"},
          "x-errors": [409, 413, 415]
        }
      }
    },
    "/api/v1/cameras/{id}": {
      "parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 1}}],
      "get": {
        "summary": "Get a camera",
        "operationId": "getCamera",
        "tags": ["cameras"],
        "responses": {
          "200": {"description": "The camera", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Camera"}}}},
          "x-errors": [404]
        }
      },
      "patch": {
        "summary": "Change some of a camera's fields",
        "operationId": "updateCamera",
        "tags": ["cameras"],
        "requestBody": {"required": true, "content": {
          "application/json": {"schema": {"$ref": "#/components/schemas/CameraPatch"}},
          "application/merge-patch+json": {"schema": {"$ref": "#/components/schemas/CameraPatch"}}}},
        "responses": {
          "200": {"description": "The camera after the change", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Camera"}}}},
          "400": {"$ref": "#/components/responses/CameraBadRequest"},
          "x-errors": [404, 409, 413, 415]
        }
      },
      "delete": {
        "summary": "Delete a camera",
        "operationId": "deleteCamera",
        "tags": ["cameras"],
        "responses": {
          "204": {"description": "Deleted"},
          "x-errors": [404]
        }
      }
    },
    "/api/v1/cameras/{id}/status": {
      "parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 1}}],
      "get": {
        "summary": "A running camera's state, rates, drops and latency",
        "operationId": "getCameraStatus",
        "tags": ["cameras"],
        "responses": {
          "200": {"description": "Its status; a camera just added that the service has not started yet is connecting, with no frames", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/CameraStatus"}}}},
          "x-errors": [404]
        }
      }
    },
    "/api/v1/cameras/{id}/snapshot.jpg": {
      "parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 1}}],
      "get": {
        "summary": "The camera's latest processed frame as JPEG",
        "operationId": "getCameraSnapshot",
        "tags": ["cameras"],
        "parameters": [
          {"name": "overlay", "in": "query", "required": false, "description": "Draw the detections (orange) and the tracks with their ids (green)", "schema": {"type": "boolean", "default": false}}
        ],
        "responses": {
          "200": {"description": "The frame", "content": {"image/jpeg": {"schema": {"type": "string", "contentMediaType": "image/jpeg"}}}},
          "x-errors": [400, 404, 503]
        }
      }
    },
    "/api/v1/cameras/{id}/live.mjpeg": {
      "parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 1}}],
      "get": {
        "summary": "The camera's live picture as MJPEG (multipart/x-mixed-replace), for an <img>",
        "description": "Streams for as long as the client stays (no Content-Length, Connection: close). The body starts with the line `--campos-mjpeg-frame`; each part has `Content-Type: image/jpeg` and `Content-Length`, the JPEG of the camera's latest processed frame (drawn as the snapshot), then the boundary line again. A part is sent at each tick of `fps` when the camera has a new frame. Each client gets at most the server's --mjpeg-rate bytes a second (frames beyond are skipped for it); at most --mjpeg-clients stream at once (503 with Retry-After beyond). A camera without frames yet streams nothing until its first; a deleted camera's stream ends. When the server has tokens this needs the viewer's or the operator's, as `Authorization: Bearer <token>` or `?token=` (an <img> cannot send headers).",
        "operationId": "getCameraLiveMjpeg",
        "x-role": "viewer-or-query",
        "tags": ["cameras"],
        "parameters": [
          {"name": "fps", "in": "query", "required": false, "description": "Frames a second at most", "schema": {"type": "number", "minimum": 0.1, "maximum": 10, "default": 5}},
          {"name": "overlay", "in": "query", "required": false, "description": "Draw the detections (orange) and the tracks with their ids (green)", "schema": {"type": "boolean", "default": false}},
          {"name": "token", "in": "query", "required": false, "description": "The viewer's or the operator's token, for clients that cannot set headers", "schema": {"type": "string"}}
        ],
        "responses": {
          "200": {"description": "The live picture, one JPEG a part", "content": {"multipart/x-mixed-replace": {"schema": {"type": "string"}, "encoding": {"part": {"contentType": "image/jpeg"}}}}},
          "x-errors": [400, 404, 503]
        }
      }
    },
    "/api/v1/cameras/{id}/calibration": {
      "parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 1}}],
      "get": {
        "summary": "The camera's active calibration",
        "operationId": "getCalibration",
        "tags": ["calibrations"],
        "responses": {
          "200": {"description": "The active version, with its solver's report when it was solved", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/StoredCalibration"}}}},
          "x-errors": [404]
        }
      },
      "put": {
        "summary": "Upload a calibration: stored as the next version and made active",
        "operationId": "putCalibration",
        "tags": ["calibrations"],
        "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Calibration"}}}},
        "responses": {
          "201": {
            "description": "Stored and active",
            "headers": {"Location": {"description": "The active calibration's URL", "schema": {"type": "string"}}},
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/StoredCalibration"}}}
          },
          "x-errors": [400, 404, 413, 415, 422]
        }
      }
    },
    "/api/v1/cameras/{id}/calibration/history": {
      "parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 1}}],
      "get": {
        "summary": "Every stored version of the camera's calibration, newest first",
        "operationId": "getCalibrationHistory",
        "tags": ["calibrations"],
        "responses": {
          "200": {"description": "The versions", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/CalibrationHistory"}}}},
          "x-errors": [404]
        }
      }
    },
    "/api/v1/cameras/{id}/calibration/{version}/activate": {
      "parameters": [
        {"name": "id", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 1}},
        {"name": "version", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 1}}
      ],
      "post": {
        "summary": "Make a stored version the active one (roll back or forward)",
        "operationId": "activateCalibration",
        "tags": ["calibrations"],
        "description": "Takes no body: send none (or {} as application/json).",
        "responses": {
          "200": {"description": "The version, now active", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/StoredCalibration"}}}},
          "x-errors": [404, 415]
        }
      }
    },
    "/api/v1/cameras/{id}/calibration/solve": {
      "parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 1}}],
      "post": {
        "summary": "Solve a calibration from control points or vanishing lines; with apply it is stored and made active",
        "operationId": "solveCalibration",
        "tags": ["calibrations"],
        "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/CalibrationSolveRequest"}}}},
        "responses": {
          "200": {"description": "The calibration, the solver's summary and the quality report", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/CalibrationSolveResult"}}}},
          "x-errors": [400, 404, 413, 415, 422]
        }
      }
    },
    "/api/v1/tracks": {
      "get": {
        "summary": "Stored world tracks, filtered, a page at a time",
        "operationId": "listTracks",
        "tags": ["tracks"],
        "description": "Tracks by ascending id. Coordinates are metres in the site's world frame (not WGS84). format=geojson gives a FeatureCollection (one LineString per track; a Point for a single point; null geometry when no point is in the window), format=csv one row per point, format=mot MOTChallenge rows (TrackMot; needs from); all three carry at most 10000 points per track (properties.truncated says when more exist; GET /api/v1/tracks/{id} reads more). The next page is at next_cursor and in the Link header (rel=next).",
        "parameters": [
          {"name": "from", "in": "query", "schema": {"$ref": "#/components/schemas/TimeParameter"}, "description": "Tracks that lasted until at least this time"},
          {"name": "to", "in": "query", "schema": {"$ref": "#/components/schemas/TimeParameter"}, "description": "Tracks that started at or before this time"},
          {"name": "bbox", "in": "query", "schema": {"type": "string", "examples": ["-10,-10,25.5,40"]}, "description": "min_x,min_y,max_x,max_y in metres: some point of the track (within from..to) lies in the box"},
          {"name": "camera", "in": "query", "schema": {"type": "integer", "minimum": 1}, "description": "Tracks this camera saw"},
          {"$ref": "#/components/parameters/TrackClass"},
          {"name": "limit", "in": "query", "schema": {"type": "integer", "minimum": 1, "maximum": 1000, "default": 100}},
          {"name": "cursor", "in": "query", "schema": {"type": "string"}, "description": "next_cursor of the previous page, unchanged"},
          {"name": "format", "in": "query", "schema": {"$ref": "#/components/schemas/TrackFormat"}},
          {"$ref": "#/components/parameters/MotFps"}
        ],
        "responses": {
          "200": {
            "description": "A page of tracks",
            "headers": {"Link": {"description": "<...&cursor=...>; rel=\"next\" when another page follows", "schema": {"type": "string"}}},
            "content": {
              "application/json": {"schema": {"$ref": "#/components/schemas/TrackList"}},
              "application/geo+json": {"schema": {"$ref": "#/components/schemas/TrackFeatureCollection"}},
              "text/csv": {"schema": {"oneOf": [{"$ref": "#/components/schemas/TrackCsv"}, {"$ref": "#/components/schemas/TrackMot"}]}}
            }
          },
          "x-errors": [400]
        }
      }
    },
    "/api/v1/tracks/points": {
      "get": {
        "summary": "Every track's points in a time window, decimated, a page at a time",
        "operationId": "listTrackPoints",
        "tags": ["tracks"],
        "description": "The bulk query: the points of every track of the window [from, to] (both required), by ascending track id and, within a track, ascending time. Tracks are selected as by GET /api/v1/tracks (bbox, camera and class select tracks; a selected track brings all its points in the window). Decimation: the window is cut into buckets of step_ms starting at from; of each track's points in the window the first of every bucket is kept, and its last point in the window too, so every track keeps its start and end in the window and has at most one point per step_ms besides its last. The default step_ms is (to - from) / 3600, rounded down (1 h: 1 s, 24 h: 24 s, 5 min: 83 ms); for format=mot, one frame (1000 / fps ms, rounded down); step_ms=0 gives every stored point. A page holds at most limit points; a track cut by a page boundary continues as the first track of the next page, with the same id. The next page is at next_cursor (JSON) and in the Link header (rel=next) for every format. Coordinates are metres in the site's world frame (not WGS84).",
        "parameters": [
          {"name": "from", "in": "query", "required": true, "schema": {"$ref": "#/components/schemas/TimeParameter"}, "description": "The window's start: only points at or after it"},
          {"name": "to", "in": "query", "required": true, "schema": {"$ref": "#/components/schemas/TimeParameter"}, "description": "The window's end: only points at or before it"},
          {"name": "bbox", "in": "query", "schema": {"type": "string", "examples": ["-10,-10,25.5,40"]}, "description": "min_x,min_y,max_x,max_y in metres: tracks with some point of the window in the box"},
          {"name": "camera", "in": "query", "schema": {"type": "integer", "minimum": 1}, "description": "Tracks this camera saw"},
          {"$ref": "#/components/parameters/TrackClass"},
          {"name": "step_ms", "in": "query", "schema": {"type": "integer", "minimum": 0, "maximum": 31622400000}, "description": "Decimation: at most one point per track per step_ms (plus its last); 0 keeps every point. Default: (to - from) / 3600; for format=mot one frame"},
          {"name": "limit", "in": "query", "schema": {"type": "integer", "minimum": 1, "maximum": 100000, "default": 20000}, "description": "Points per page at most"},
          {"name": "cursor", "in": "query", "schema": {"type": "string"}, "description": "next_cursor of the previous page, unchanged (the other parameters must stay the same)"},
          {"name": "format", "in": "query", "schema": {"type": "string", "enum": ["json", "ndjson", "csv", "mot"], "default": "json"}},
          {"$ref": "#/components/parameters/MotFps"}
        ],
        "responses": {
          "200": {
            "description": "A page of points",
            "headers": {"Link": {"description": "<...&cursor=...>; rel=\"next\" when another page follows", "schema": {"type": "string"}}},
            "content": {
              "application/json": {"schema": {"$ref": "#/components/schemas/TrackPointsPage"}},
              "application/x-ndjson": {"schema": {"type": "string", "description": "One TrackPoints object per line (LF), the page's tracks in order; the next page only in the Link header"}},
              "text/csv": {"schema": {"oneOf": [{"$ref": "#/components/schemas/TrackCsv"}, {"$ref": "#/components/schemas/TrackMot"}]}}
            }
          },
          "x-errors": [400]
        }
      }
    },
    "/api/v1/tracks/{id}": {
      "parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "integer", "minimum": 1}}],
      "get": {
        "summary": "A stored track and its points",
        "operationId": "getTrack",
        "tags": ["tracks"],
        "parameters": [
          {"name": "from", "in": "query", "schema": {"$ref": "#/components/schemas/TimeParameter"}, "description": "Only points at or after this time"},
          {"name": "to", "in": "query", "schema": {"$ref": "#/components/schemas/TimeParameter"}, "description": "Only points at or before this time"},
          {"name": "max_points", "in": "query", "schema": {"type": "integer", "minimum": 1, "maximum": 100000, "default": 10000}, "description": "The earliest this many points; truncated says when more exist"},
          {"name": "format", "in": "query", "schema": {"$ref": "#/components/schemas/TrackFormat"}},
          {"$ref": "#/components/parameters/MotFps"}
        ],
        "responses": {
          "200": {
            "description": "The track",
            "content": {
              "application/json": {"schema": {"$ref": "#/components/schemas/TrackDetail"}},
              "application/geo+json": {"schema": {"$ref": "#/components/schemas/TrackFeatureCollection"}},
              "text/csv": {"schema": {"oneOf": [{"$ref": "#/components/schemas/TrackCsv"}, {"$ref": "#/components/schemas/TrackMot"}]}}
            }
          },
          "x-errors": [400, 404]
        }
      }
    }
  },
  "components": {
    "securitySchemes": {"bearer": {"type": "http", "scheme": "bearer", "description": "The operator's token (--api-token) or the viewer's (--viewer-token); see the operations' x-role"},
      "token": {"type": "apiKey", "in": "query", "name": "token", "description": "A token as a query parameter (the stream and the live MJPEG only)"}},
    "parameters": {
      "TrackClass": {"name": "class", "in": "query", "schema": {"type": "string", "pattern": "^(unknown|person|bicycle|car|motorcycle|bus|truck)(,(unknown|person|bicycle|car|motorcycle|bus|truck))*$"}, "examples": {"people": {"value": "person"}, "vehicles": {"value": "bicycle,car,motorcycle,bus,truck"}}, "description": "Tracks of these classes (ObjectClass), separated by commas; any other name is a 400"},
      "MotFps": {"name": "fps", "in": "query", "schema": {"type": "number", "exclusiveMinimum": 0, "maximum": 1000, "default": 10}, "description": "format=mot only: frames per second of its frame numbers (10: the default stream rate, so one stored point a frame)"}
    },
    "schemas": {
      "CameraStatus": {
        "type": "object",
        "properties": {
          "id": {"type": "integer"},
          "state": {"enum": ["connecting", "streaming", "stalled", "reconnecting", "failed", "disabled"]},
          "since": {"type": ["string", "null"], "format": "date-time", "description": "When it entered this state"},
          "last_error": {"type": "string", "description": "The last failure in words; kept after it recovers"},
          "failure": {"enum": ["refused", "no_route", "unauthorized", "not_found", "timeout", "codec", "closed", "other", null], "description": "The class of last_error while there is one (null otherwise): connection refused, no route to the host (or its name does not resolve), credentials refused (401, 403), no such stream (404) or file, no answer within the timeout (or stalled), cannot be decoded, the stream ended or dropped, anything else"},
          "failures": {"type": "object", "description": "The stream's failed opens and reads (and stalls) since the camera started, by class: every class of failure, each a count", "additionalProperties": {"type": "integer", "minimum": 0}},
          "positioning": {"type": "boolean", "description": "It has a usable calibration: its targets reach the world"},
          "positioning_error": {"type": "string", "description": "Why not, when not"},
          "frame_size": {"type": ["object", "null"], "properties": {"width": {"type": "integer"}, "height": {"type": "integer"}}},
          "fps_in": {"type": "number", "description": "Frames read per second, last 5 s"},
          "fps_out": {"type": "number", "description": "Frames processed per second, last 5 s"},
          "frames_in": {"type": "integer"},
          "frames_processed": {"type": "integer"},
          "frames_analysed": {"type": "integer", "description": "Of the frames processed, those the detector analysed: all of them unless options.detect_fps passes some over (the hybrid analyses every frame, its CNN at that rate)"},
          "frames_dropped": {"type": "integer", "description": "Read but not processed: processing fell behind and the oldest frames went"},
          "reconnects": {"type": "integer"},
          "processing_ms": {"type": "number", "description": "Pipeline time per frame, median of the last 200"},
          "latency_ms": {"type": "number", "description": "Capture to the end of processing, median of the last 200"},
          "last_frame": {"type": ["string", "null"], "format": "date-time"},
          "tracks": {"type": "integer", "description": "Image tracks it follows now"},
          "detector": {"enum": ["motion", "cnn", "hybrid", ""], "description": "The detector kind running (options.detector asks for one); empty before the camera has started one"},
          "detector_note": {"type": "string", "description": "Empty, or why the detector running is not the one options.detector asks for (a missing or corrupt model file: it runs motion)"}
        }
      },
      "ObjectClass": {"enum": ["unknown", "person", "bicycle", "car", "motorcycle", "bus", "truck"], "description": "What a target is: a person or a road vehicle as the CNN detector names it, or unknown where the motion detector cannot tell"},
      "Health": {
        "type": "object", "required": ["status", "version"],
        "properties": {"status": {"const": "ok"}, "version": {"type": "string"}}
      },
      "Readiness": {
        "type": "object", "required": ["status", "database"],
        "properties": {"status": {"const": "ready"}, "database": {"const": "ok"}}
      },
      "Camera": {
        "type": "object",
        "required": ["id", "name", "url", "enabled", "description", "options", "created_at", "updated_at", "calibration_version"],
        "additionalProperties": false,
        "properties": {
          "id": {"type": "integer", "minimum": 1, "description": "Assigned by the server, never reused"},
          "name": {"$ref": "#/components/schemas/CameraName"},
          "url": {"$ref": "#/components/schemas/CameraUrl"},
          "enabled": {"type": "boolean"},
          "description": {"type": "string", "maxLength": 2048},
          "options": {"$ref": "#/components/schemas/CameraOptions"},
          "created_at": {"type": "string", "format": "date-time"},
          "updated_at": {"type": "string", "format": "date-time"},
          "calibration_version": {"type": ["integer", "null"], "minimum": 1, "description": "The version of the camera's active calibration; null when it has none (then GET .../calibration answers 404)"}
        }
      },
      "SiteArea": {
        "type": "object", "required": ["name", "outline"], "additionalProperties": false,
        "properties": {
          "name": {"type": "string", "minLength": 1, "maxLength": 128},
          "outline": {"type": "array", "minItems": 3, "maxItems": 1000, "description": "The polygon's vertices [x, y], metres in the world frame, not repeating the first",
                      "items": {"type": "array", "minItems": 2, "maxItems": 2, "items": {"type": "number"}}}
        }
      },
      "SiteAreas": {
        "type": "object", "required": ["areas"], "additionalProperties": false,
        "properties": {"areas": {"type": "array", "maxItems": 64, "items": {"$ref": "#/components/schemas/SiteArea"}, "description": "Names unique"}}
      },
      "Site": {
        "type": "object", "required": ["areas", "plan", "coverage", "updated_at"], "additionalProperties": false,
        "properties": {
          "areas": {"type": "array", "items": {"$ref": "#/components/schemas/SiteArea"}},
          "plan": {
            "type": ["object", "null"],
            "description": "Pixel anchor_px (x right, y down from the image's top-left corner) shows world point anchor_world; image x runs along world +X, image y along world -Y",
            "properties": {
              "image": {"type": "string", "description": "The image's URL"},
              "metres_per_px": {"type": "number", "exclusiveMinimum": 0},
              "anchor_px": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
              "anchor_world": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
              "width_px": {"type": "integer", "minimum": 1},
              "height_px": {"type": "integer", "minimum": 1},
              "source": {"type": "string", "description": "Who made it"}
            }
          },
          "coverage": {
            "type": "object", "description": "Fusion's coverage rule: a camera sees a ground point where a person this tall is at least this many pixels tall in its image, their middle inside it, within its options.max_range_m",
            "properties": {"person_height_m": {"type": "number"}, "min_person_px": {"type": "number"}}
          },
          "updated_at": {"type": ["string", "null"], "format": "date-time"}
        }
      },
      "CameraList": {
        "type": "object", "required": ["cameras"], "additionalProperties": false,
        "properties": {"cameras": {"type": "array", "items": {"$ref": "#/components/schemas/Camera"}}}
      },
      "CameraName": {
        "type": "string", "minLength": 1, "maxLength": 128,
        "description": "Unique, compared without regard to ASCII case; no control characters, no leading or trailing space"
      },
      "CameraUrl": {
        "type": "string", "minLength": 1, "maxLength": 2048,
        "description": "rtsp://, rtsps://, http://, https:// (with a host), file:///absolute/path or file:relative/path, v4l2:///dev/videoN or /dev/videoN, an image sequence such as frames/%06d.jpg, or sim://SCENE. Credentials (rtsp://user:password@host/...) are write-only: every answer shows the password as *** (rtsp://admin:***@192.0.2.10/stream1; a user alone is shown as it is). In a url sent, the password *** stands for the camera's stored password, so that the url as shown, sent back or edited in place (another host, path or user), keeps it; other user info replaces the stored one, and a url without user info has no credentials. *** with no stored password (at POST, or for a camera without one) is 400. In a user or password write @, :, /, ? and # percent-encoded; no @ may follow the host.",
        "examples": ["rtsp://192.0.2.10:554/stream1", "/dev/video0", "frames/%06d.jpg", "sim://demo"]
      },
      "CameraCreate": {
        "type": "object", "required": ["name", "url"], "additionalProperties": false,
        "properties": {
          "name": {"$ref": "#/components/schemas/CameraName"},
          "url": {"$ref": "#/components/schemas/CameraUrl"},
          "enabled": {"type": "boolean", "default": true},
          "description": {"type": "string", "maxLength": 2048, "default": ""},
          "options": {"$ref": "#/components/schemas/CameraOptions"}
        }
      },
      "CameraOptions": {
        "type": "object", "additionalProperties": false,
        "description": "What the camera's pipeline runs. A PATCH that sends options replaces them all (a field left out takes its default); the camera restarts with them.",
        "properties": {
          "detector": {"enum": ["motion", "cnn", "hybrid"], "default": "hybrid", "description": "What finds the targets: motion (the background model: anything that moves, no classes), cnn (the packaged person and vehicle CNN on every analysed frame), hybrid (the CNN a few times a second and the motion model between). Without a usable model file the camera runs motion; its status says so (detector, detector_note)"},
          "model": {"enum": ["ours", "mog2"], "default": "ours", "description": "Background model: the sample-based model, or OpenCV's MOG2"},
          "shadow": {"type": "string", "default": "both", "description": "Shadow tests: none, both (band + colour), or band, colour, texture joined by +"},
          "grey": {"type": "boolean", "default": false, "description": "Force the grey model (ours only): about twice as fast, weaker against shadows"},
          "max_range_m": {"type": "number", "minimum": 0, "maximum": 100000, "default": 0, "description": "The farthest the camera sees anyone, in metres on the ground from the point under it (a wall, a fence, a view past the site): fusion counts it as seeing nothing beyond. 0: the range its calibration gives, where a person 1.7 m tall is at least 30 pixels tall in its image"},
          "detect_fps": {"type": "number", "minimum": 0, "maximum": 1000, "default": 0, "description": "Frames analysed a second of the stream's time. 0: the detector's default (motion and cnn: every frame; hybrid: its CNN at 2.5 Hz). For the hybrid it is the CNN's rate, its motion model running on every frame; for motion and cnn the frames between are decoded and passed over, fusion's filter carrying the targets"},
          "analysis_long_side": {"type": "integer", "minimum": 0, "maximum": 8192, "default": 800, "description": "The frames are analysed at a working size: the stream's divided by the smallest whole factor that brings its longer side to at most this many pixels (768x576 stays, 1280x720 and 1920x1080 become 640x360). 0: as the stream gives them; otherwise at least 64. Boxes and positions are in the stream's own pixels"}
        }
      },
      "CameraPatch": {
        "type": "object", "additionalProperties": false,
        "properties": {
          "name": {"$ref": "#/components/schemas/CameraName"},
          "url": {"$ref": "#/components/schemas/CameraUrl"},
          "enabled": {"type": "boolean"},
          "description": {"type": "string", "maxLength": 2048},
          "options": {"$ref": "#/components/schemas/CameraOptions"}
        }
      },
      "StreamMessage": {
        "description": "A message the server sends on /api/v1/stream",
        "oneOf": [
          {"$ref": "#/components/schemas/StreamPositions"}, {"$ref": "#/components/schemas/StreamCamera"},
          {"$ref": "#/components/schemas/StreamTrackEnd"}, {"$ref": "#/components/schemas/StreamSubscribed"},
          {"$ref": "#/components/schemas/StreamError"}
        ],
        "discriminator": {"propertyName": "type"}
      },
      "StreamPositions": {
        "type": "object", "required": ["type", "time", "latest_capture", "targets"], "additionalProperties": false,
        "properties": {
          "type": {"const": "positions"},
          "time": {"type": "integer", "description": "Unix ms, UTC"},
          "latest_capture": {"type": "integer", "description": "Capture time (Unix ms) of the newest frame in these positions; 0 when none"},
          "targets": {"type": "array", "items": {"$ref": "#/components/schemas/StreamTarget"}}
        }
      },
      "StreamTarget": {
        "type": "object", "required": ["id", "x", "y", "vx", "vy", "cov", "height", "cameras", "class"], "additionalProperties": false,
        "properties": {
          "id": {"type": "integer", "description": "World track id"},
          "x": {"type": "number", "description": "metres, world frame"},
          "y": {"type": "number", "description": "metres, world frame"},
          "vx": {"type": "number", "description": "metres per second"},
          "vy": {"type": "number", "description": "metres per second"},
          "cov": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3, "description": "Position covariance [xx, xy, yy], m^2"},
          "height": {"type": ["number", "null"], "description": "metres; null when unknown"},
          "cameras": {"type": "array", "items": {"type": "integer"}, "description": "The cameras that see it"},
          "class": {"$ref": "#/components/schemas/ObjectClass"}
        }
      },
      "StreamCamera": {
        "type": "object", "required": ["type", "time", "camera", "name", "state", "error"], "additionalProperties": false,
        "properties": {
          "type": {"const": "camera"},
          "time": {"type": "integer"},
          "camera": {"type": "integer"},
          "name": {"type": "string"},
          "state": {"enum": ["connecting", "streaming", "stalled", "reconnecting", "failed", "disabled", "deleted"], "description": "deleted: the camera was removed; no more messages about it"},
          "error": {"type": "string", "description": "The last error in words; empty when none"}
        }
      },
      "StreamTrackEnd": {
        "type": "object", "required": ["type", "time", "id", "start", "cameras"], "additionalProperties": false,
        "description": "A client with a camera filter gets the ends of the tracks one of its cameras saw",
        "properties": {"type": {"const": "track_end"}, "time": {"type": "integer"}, "id": {"type": "integer"}, "start": {"type": "integer", "description": "Unix ms of the track's start"}, "cameras": {"type": "array", "items": {"type": "integer"}, "description": "Every camera that saw the track while it was reported, ascending"}}
      },
      "StreamSubscribe": {
        "type": "object", "required": ["type"], "additionalProperties": false,
        "description": "Sent by the client: replaces its filter (absent or null: everything)",
        "properties": {
          "type": {"const": "subscribe"},
          "cameras": {"type": ["array", "null"], "items": {"type": "integer", "minimum": 1}, "minItems": 1},
          "bbox": {"type": ["array", "null"], "items": {"type": "number"}, "minItems": 4, "maxItems": 4, "description": "[min_x, min_y, max_x, max_y], metres"}
        }
      },
      "StreamSubscribed": {
        "type": "object", "required": ["type", "time", "cameras", "bbox"], "additionalProperties": false,
        "properties": {
          "type": {"const": "subscribed"}, "time": {"type": "integer"},
          "cameras": {"type": ["array", "null"], "items": {"type": "integer"}},
          "bbox": {"type": ["array", "null"], "items": {"type": "number"}}
        }
      },
      "StreamError": {
        "type": "object", "required": ["type", "time", "message"], "additionalProperties": false,
        "properties": {"type": {"const": "error"}, "time": {"type": "integer"}, "message": {"type": "string"}}
      },
      "ImageSize": {
        "type": "object", "required": ["width", "height"], "additionalProperties": false,
        "properties": {"width": {"type": "integer", "minimum": 1, "maximum": 100000}, "height": {"type": "integer", "minimum": 1, "maximum": 100000}},
        "description": "Pixels; must be the camera's frame size once it streams"
      },
      "Calibration": {
        "type": "object",
        "required": ["version", "image_size", "intrinsics", "distortion", "camera_from_world"],
        "description": "campos's calibration JSON, schema version 1. X_c = R X_w + t (camera_from_world; metres, world Z up); pixels with (0, 0) the centre of the top-left pixel. R must be a rotation (orthonormal, det +1, to 1e-6), fx and fy positive, every number finite. summary and quality (as the solve writes them) are accepted and ignored.",
        "properties": {
          "version": {"const": 1},
          "source": {"type": "string", "description": "How it was made (free text)"},
          "image_size": {"$ref": "#/components/schemas/ImageSize"},
          "intrinsics": {"type": "object", "required": ["fx", "fy", "cx", "cy"], "additionalProperties": false,
            "properties": {"fx": {"type": "number", "exclusiveMinimum": 0}, "fy": {"type": "number", "exclusiveMinimum": 0}, "cx": {"type": "number"}, "cy": {"type": "number"}, "skew": {"type": "number", "default": 0}}},
          "distortion": {"type": "object", "required": ["model"], "additionalProperties": false,
            "properties": {"model": {"enum": ["none", "opencv", "tsai"]}, "k1": {"type": "number"}, "k2": {"type": "number"}, "p1": {"type": "number"}, "p2": {"type": "number"}, "k3": {"type": "number"}}},
          "camera_from_world": {"type": "object", "required": ["rotation", "translation_m"], "additionalProperties": false,
            "properties": {
              "rotation": {"type": "array", "minItems": 3, "maxItems": 3, "items": {"type": "array", "minItems": 3, "maxItems": 3, "items": {"type": "number"}}},
              "translation_m": {"type": "array", "minItems": 3, "maxItems": 3, "items": {"type": "number"}}}},
          "ground_z_m": {"type": "number", "default": 0},
          "camera_centre_m": {"type": "array", "items": {"type": "number"}, "description": "Derived: written, ignored on reading"},
          "summary": {"type": "object"},
          "quality": {"type": "object"}
        }
      },
      "StoredCalibration": {
        "type": "object",
        "required": ["camera_id", "version", "active", "method", "created_at", "calibration"],
        "additionalProperties": false,
        "properties": {
          "camera_id": {"type": "integer", "minimum": 1},
          "version": {"type": "integer", "minimum": 1, "description": "1, 2, ... per camera"},
          "active": {"type": "boolean", "description": "At most one version per camera is active"},
          "method": {"type": "string", "examples": ["upload", "points", "vanishing"]},
          "created_at": {"type": "string", "format": "date-time"},
          "calibration": {"$ref": "#/components/schemas/Calibration"},
          "summary": {"type": "object", "description": "The solver's summary, when it was solved"},
          "quality": {"type": "object", "description": "The quality report, when it was solved"},
          "vanishing": {"type": "object", "description": "The vanishing points, when solved from vanishing lines"},
          "inputs": {"$ref": "#/components/schemas/CalibrationSolveRequest", "description": "What the solve was given (without apply), when it was solved: a client re-editing the calibration starts from it"}
        }
      },
      "CalibrationHistory": {
        "type": "object", "required": ["camera_id", "active_version", "calibrations"], "additionalProperties": false,
        "properties": {
          "camera_id": {"type": "integer", "minimum": 1},
          "active_version": {"type": ["integer", "null"]},
          "calibrations": {"type": "array", "items": {"$ref": "#/components/schemas/StoredCalibration"}, "description": "Newest first"}
        }
      },
      "Correspondence": {
        "type": "object", "required": ["u", "v", "x", "y", "z"], "additionalProperties": false,
        "description": "A pixel (u, v) and its world point (x, y, z), metres, Z up",
        "properties": {"u": {"type": "number"}, "v": {"type": "number"}, "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "name": {"type": "string"}}
      },
      "KnownSegment": {
        "type": "object", "required": ["a_px", "b_px", "length_m"], "additionalProperties": false,
        "description": "A known length checked in the quality report: both ends on the ground, or (vertical) b straight above a",
        "properties": {
          "a_px": {"type": "array", "minItems": 2, "maxItems": 2, "items": {"type": "number"}},
          "b_px": {"type": "array", "minItems": 2, "maxItems": 2, "items": {"type": "number"}},
          "length_m": {"type": "number", "exclusiveMinimum": 0},
          "vertical": {"type": "boolean", "default": false},
          "name": {"type": "string"}
        }
      },
      "CalibrationSolveRequest": {
        "type": "object", "required": ["method", "image_size"], "additionalProperties": false,
        "description": "The inputs of `campos calibrate points` (correspondences, intrinsics, ransac, threshold_px, ground_z_m) or `campos calibrate vanishing` (lines: the same JSON as its --lines file). A solver failure (too few or degenerate inputs) is a 422 and stores nothing.",
        "properties": {
          "method": {"enum": ["points", "vanishing"]},
          "image_size": {"$ref": "#/components/schemas/ImageSize"},
          "correspondences": {"type": "array", "items": {"$ref": "#/components/schemas/Correspondence"}, "description": "points: >= 4 (with intrinsics, or all on one horizontal plane), else >= 6"},
          "intrinsics": {"$ref": "#/components/schemas/Calibration"},
          "ransac": {"type": "boolean", "default": false},
          "threshold_px": {"type": "number", "default": 4},
          "ground_z_m": {"type": "number", "default": 0},
          "lines": {"type": "object", "description": "vanishing: {x: [[u1,v1,u2,v2],...], y: [...], z: [...] (optional), origin_px: [u,v], reference: {axis, segment_px, length_m} or {camera_height_m}}"},
          "check": {"type": "array", "items": {"$ref": "#/components/schemas/Correspondence"}, "description": "Independent points: the quality report is over them"},
          "segments": {"type": "array", "items": {"$ref": "#/components/schemas/KnownSegment"}},
          "apply": {"type": "boolean", "default": false, "description": "Store the result as the next version and make it active"}
        }
      },
      "CalibrationSolveResult": {
        "type": "object", "required": ["calibration", "summary", "quality", "applied"], "additionalProperties": false,
        "properties": {
          "calibration": {"$ref": "#/components/schemas/Calibration"},
          "summary": {"type": "object", "description": "termination, message, iterations, initial_rms_px, final_rms_px, rejected, warnings"},
          "quality": {"type": "object", "description": "rms_px, max_px, rms_ground_m, points, segments, error_grid"},
          "vanishing": {"type": "object", "description": "method vanishing: the vanishing points and uncertainties"},
          "applied": {"type": "boolean"},
          "version": {"type": "integer", "minimum": 1, "description": "The stored version, when applied"}
        }
      },
      "TimeParameter": {
        "type": "string", "description": "Unix milliseconds, or RFC 3339 with a zone (Z or +hh:mm)",
        "examples": ["1797052833120", "2026-12-12T05:20:33.120Z"]
      },
      "TrackFormat": {"type": "string", "enum": ["json", "geojson", "csv", "mot"], "default": "json", "description": "mot: MOTChallenge rows (TrackMot); it needs from, where its frames start"},
      "TrackPoints": {
        "type": "object", "required": ["id", "start_ms", "end_ms", "last_ms", "point_count", "class", "cameras", "t0_ms", "dt_ms", "x", "y"],
        "description": "One track's points in a page, as columns: point i is at time t0_ms + dt_ms[i], at (x[i], y[i])",
        "properties": {
          "id": {"type": "integer", "minimum": 1},
          "start_ms": {"type": "integer", "description": "The track's first stored point, Unix ms"},
          "end_ms": {"type": ["integer", "null"], "description": "When the track ended, Unix ms; null while it is live"},
          "last_ms": {"type": "integer", "description": "The track's last stored point, Unix ms"},
          "point_count": {"type": "integer", "description": "Points stored for the track (all of them, before the window and decimation)"},
          "class": {"$ref": "#/components/schemas/ObjectClass", "description": "The track's class (as TrackSummary's)"},
          "cameras": {"type": "array", "items": {"type": "integer"}, "description": "Every camera that saw it"},
          "t0_ms": {"type": "integer", "description": "Unix ms of the first point here"},
          "dt_ms": {"type": "array", "items": {"type": "integer", "minimum": 0}, "description": "Each point's time after t0_ms, ms, ascending"},
          "x": {"type": "array", "items": {"type": "number"}, "description": "metres, world frame, to the millimetre"},
          "y": {"type": "array", "items": {"type": "number"}, "description": "metres, world frame, to the millimetre"}
        }
      },
      "TrackPointsPage": {
        "type": "object", "required": ["from_ms", "to_ms", "step_ms", "points", "tracks", "next_cursor"],
        "properties": {
          "from_ms": {"type": "integer"}, "to_ms": {"type": "integer"},
          "step_ms": {"type": "integer", "description": "The decimation step used (0: none)"},
          "points": {"type": "integer", "description": "Points in this page"},
          "tracks": {"type": "array", "items": {"$ref": "#/components/schemas/TrackPoints"}},
          "next_cursor": {"type": ["string", "null"], "description": "Pass as cursor for the next page; null on the last"}
        }
      },
      "TrackMot": {
        "type": "string",
        "description": "MOTChallenge rows in world coordinates, LF lines, no header: frame,id,bb_left,bb_top,bb_width,bb_height,conf,x,y,z,class. frame = floor((t_ms - from) * fps / 1000) + 1 (1-based, counted from the query's from at fps frames a second); id = the world track id; bb_left, bb_top, bb_width, bb_height = -1 (no image box: fused world positions); conf = 1; x, y = the world position in metres (site frame); z = 0 (on the ground plane); class = the track's class (ObjectClass), after the ten columns of MOTChallenge's results in world coordinates so that their readers, which read by position, are not disturbed. At most one row per frame and track (its first point in the frame). Example: 1,17,-1,-1,-1,-1,1,3.25,-0.5,0,person"
      },
      "TrackSummary": {
        "type": "object", "required": ["id", "start", "end", "last", "cameras", "point_count", "bbox", "class"],
        "properties": {
          "id": {"type": "integer", "minimum": 1, "description": "The world track id, unique across restarts"},
          "start": {"type": "string", "format": "date-time", "description": "First stored point"},
          "end": {"type": ["string", "null"], "format": "date-time", "description": "When the track ended; null while it is live"},
          "last": {"type": "string", "format": "date-time", "description": "Last stored point"},
          "cameras": {"type": "array", "items": {"type": "integer"}, "description": "Every camera that saw it"},
          "point_count": {"type": "integer", "minimum": 0},
          "bbox": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4, "description": "min_x, min_y, max_x, max_y of its points, metres, world frame"},
          "class": {"$ref": "#/components/schemas/ObjectClass", "description": "The class of its latest point that had one (unknown never replaces a known class); unknown for tracks stored before classes were"}
        }
      },
      "TrackPoint": {
        "type": "object", "required": ["t", "x", "y", "cov", "height", "cameras"],
        "properties": {
          "t": {"type": "string", "format": "date-time"},
          "x": {"type": "number", "description": "metres, world frame"},
          "y": {"type": "number", "description": "metres, world frame"},
          "cov": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3, "description": "position covariance xx, xy, yy in m^2"},
          "height": {"type": ["number", "null"], "description": "metres; null when unknown"},
          "cameras": {"type": "array", "items": {"type": "integer"}, "description": "The cameras behind this position"}
        }
      },
      "TrackList": {
        "type": "object", "required": ["tracks", "next_cursor"],
        "properties": {
          "tracks": {"type": "array", "items": {"$ref": "#/components/schemas/TrackSummary"}},
          "next_cursor": {"type": ["string", "null"], "description": "Pass as cursor for the next page; null on the last"}
        }
      },
      "TrackDetail": {
        "allOf": [{"$ref": "#/components/schemas/TrackSummary"}],
        "type": "object", "required": ["points", "truncated"],
        "properties": {
          "points": {"type": "array", "items": {"$ref": "#/components/schemas/TrackPoint"}, "description": "In time order"},
          "truncated": {"type": "boolean", "description": "More points matched than max_points"}
        }
      },
      "TrackFeatureCollection": {
        "type": "object", "required": ["type", "campos:frame", "features"],
        "description": "GeoJSON (RFC 7946) in the site's metric world frame by prior agreement (RFC 7946 section 4): coordinates are [x, y] in metres, NOT WGS84 longitude/latitude. Each Feature's properties are the TrackSummary plus times (one per coordinate) and truncated.",
        "properties": {
          "type": {"const": "FeatureCollection"},
          "campos:frame": {"type": "object", "description": "Says the frame and units: crs, units (m), description"},
          "features": {"type": "array", "items": {"type": "object"}}
        }
      },
      "TrackCsv": {
        "type": "string",
        "description": "RFC 4180, CRLF lines, a header row then one row per point: track_id,t_ms,x,y,cov_xx,cov_xy,cov_yy,height,cameras,class (class: the track's, ObjectClass; height empty when unknown; several cameras are quoted, \"1,3\")"
      },
      "Session": {
        "type": "object",
        "required": ["role", "token_required", "map_tiles"],
        "properties": {
          "role": {"type": "string", "enum": ["viewer", "operator"], "description": "What the caller's token may do; operator when the server has no tokens"},
          "token_required": {"type": "boolean"},
          "map_tiles": {"type": "string", "description": "The street map's tile URL template ({z}/{x}/{y}), the server's --map-tiles"}
        }
      },
      "AuditEntry": {
        "type": "object",
        "required": ["id", "time", "role", "client", "method", "target", "status", "detail", "summary"],
        "properties": {
          "id": {"type": "integer"}, "time": {"type": "string", "format": "date-time"},
          "role": {"type": "string", "enum": ["none", "viewer", "operator"]},
          "client": {"type": "string"}, "method": {"type": "string"}, "target": {"type": "string"},
          "status": {"type": "integer"}, "detail": {"type": "string"}, "summary": {"type": "string"}
        }
      },
      "AuditPage": {
        "type": "object",
        "required": ["entries", "next_cursor"],
        "properties": {
          "entries": {"type": "array", "items": {"$ref": "#/components/schemas/AuditEntry"}},
          "next_cursor": {"type": ["string", "null"]}
        }
      },
      "Problem": {
        "type": "object", "required": ["type", "title", "status", "detail"],
        "description": "RFC 9457 problem details",
        "properties": {
          "type": {"type": "string", "format": "uri", "examples": ["urn:campos:problem:invalid-field"]},
          "title": {"type": "string"},
          "status": {"type": "integer"},
          "detail": {"type": "string"},
          "field": {"type": "string", "description": "JSON pointer to the first field at fault"},
          "errors": {"type": "array", "items": {"type": "object", "required": ["field", "detail"],
            "properties": {"field": {"type": "string"}, "detail": {"type": "string"}}}}
        }
      }
    },
    "responses": {
      "BadRequest": {"description": "Malformed JSON or an invalid field", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "CameraBadRequest": {"description": "Malformed JSON or an invalid field; or, with field /url, a source that is not there: a file that does not exist, is a folder or cannot be read by the server, an image sequence without its folder or any image, a sim:// scene that does not load or lacks the camera named. Checked at POST, and at PATCH for a url other than the camera's; RTSP, HTTP and V4L2 sources are not probed (their failures show in the camera's status)", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "Unauthorized": {"description": "The server has tokens, and the request carries none or a wrong one", "headers": {"WWW-Authenticate": {"schema": {"type": "string"}}}, "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "Forbidden": {"description": "The viewer's token, on an operation that needs the operator's", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "NotFound": {"description": "No such resource", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "Conflict": {"description": "The name is taken", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "TooManyRequests": {"description": "The client is over its request rate; the Retry-After header says in how many seconds to try again", "headers": {"Retry-After": {"schema": {"type": "integer", "minimum": 1}}}, "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "PayloadTooLarge": {"description": "The body is over 1 MiB", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "UnsupportedMediaType": {"description": "The body is not application/json", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "Unprocessable": {"description": "Understood, but not usable: an invalid calibration, an image size other than the camera's, a solve that fails; the problem names the field", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "Unavailable": {"description": "Not ready", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}}
    }
  }
}
)json";

// The error answers operations share, by status. An operation's "responses" lists the codes it
// can answer with one of these in "x-errors" ([400, 401, 404]); each becomes a $ref to it before
// the document is served, in the order of the codes.
constexpr std::pair<std::string_view, std::string_view> kSharedErrors[] = {
    {"400", "BadRequest"},
    {"401", "Unauthorized"},
    {"403", "Forbidden"},
    {"404", "NotFound"},
    {"409", "Conflict"},
    {"413", "PayloadTooLarge"},
    {"415", "UnsupportedMediaType"},
    {"422", "Unprocessable"},
    {"429", "TooManyRequests"},
    {"503", "Unavailable"},
};

void ExpandSharedErrors(nlohmann::ordered_json* responses) {
  auto listed = responses->find("x-errors");
  if (listed == responses->end()) return;
  nlohmann::ordered_json codes = std::move(*listed);
  responses->erase("x-errors");
  for (const auto& code : codes) {
    const std::string status = std::to_string(code.get<int>());
    // A code without a shared answer gets a $ref that resolves to nothing, which the tests
    // (every $ref resolves) catch.
    std::string name = "missing-" + status;
    for (const auto& [shared_status, shared_name] : kSharedErrors) {
      if (shared_status == status) name = shared_name;
    }
    (*responses)[status] = {{"$ref", "#/components/responses/" + name}};
  }
  std::vector<std::pair<std::string, nlohmann::ordered_json>> sorted;
  for (auto& [status, answer] : responses->items()) sorted.emplace_back(status, std::move(answer));
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  nlohmann::ordered_json ordered = nlohmann::ordered_json::object();
  for (auto& [status, answer] : sorted) ordered[status] = std::move(answer);
  *responses = std::move(ordered);
}

// Each operation's "x-role" (api/auth.hpp Access: open, viewer, viewer-or-query, operator;
// when absent, viewer for a GET and operator otherwise) gives its "security" and adds the 401 and
// 403 answers it can give to its "x-errors".
void ApplyRole(std::string_view method, nlohmann::ordered_json* operation) {
  if (!operation->contains("x-role"))
    (*operation)["x-role"] = method == "get" ? "viewer" : "operator";
  const std::string role = (*operation)["x-role"].get<std::string>();
  if (role == "open") return;
  nlohmann::ordered_json security = {{{"bearer", nlohmann::ordered_json::array()}}};
  if (role == "viewer-or-query") security.push_back({{"token", nlohmann::ordered_json::array()}});
  security.push_back(nlohmann::ordered_json::object());  // a server without tokens needs none
  (*operation)["security"] = std::move(security);
  nlohmann::ordered_json& responses = (*operation)["responses"];
  nlohmann::ordered_json& errors = responses["x-errors"];
  if (errors.is_null()) errors = nlohmann::ordered_json::array();
  errors.push_back(401);
  if (role == "operator") errors.push_back(403);
  std::vector<int> codes = errors.get<std::vector<int>>();
  std::sort(codes.begin(), codes.end());
  errors = codes;
}

}  // namespace

const nlohmann::ordered_json& OpenApiDocument() {
  static const nlohmann::ordered_json document = [] {
    nlohmann::ordered_json doc = nlohmann::ordered_json::parse(kDocument);
    doc["info"]["version"] = engine::kVersion;
    for (auto& [path, item] : doc["paths"].items()) {
      for (auto& [method, operation] : item.items()) {
        if (operation.is_object() && operation.contains("responses")) {
          ApplyRole(method, &operation);
          ExpandSharedErrors(&operation["responses"]);
        }
      }
    }
    return doc;
  }();
  return document;
}

void AddOpenApiRoute(Router* router) {
  router->Add(
      "GET", std::string(kApiPrefix) + "/openapi.json",
      [](const Request&, const PathParams&) { return JsonResponse(200, OpenApiDocument()); });
  // The stream's WebSocket is upgraded by the transport before the Api sees a request; its
  // route here answers a plain GET, and keeps the document and the router in agreement.
  AddStreamRoutes(router);
}

}  // namespace campos::api
