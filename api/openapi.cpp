// GET /api/v1/openapi.json: the OpenAPI 3.1 description of every endpoint. A test checks that its
// paths and methods are exactly the router's, and that answers match the schemas named here.
#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "engine/version.hpp"

namespace campos::api {
namespace {

constexpr const char* kDocument = R"json(
{
  "openapi": "3.1.0",
  "info": {
    "title": "campos",
    "summary": "Camera positioning service",
    "description": "Registers cameras and serves their state. Errors are RFC 9457 problem details (application/problem+json). When the server has an API token, every mutating request needs `Authorization: Bearer <token>`.",
    "license": {"name": "see the repository"}
  },
  "servers": [{"url": "/"}],
  "paths": {
    "/healthz": {
      "get": {
        "summary": "Liveness: the process answers",
        "operationId": "getHealth",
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
        "tags": ["health"],
        "responses": {
          "200": {"description": "Ready", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Readiness"}}}},
          "503": {"$ref": "#/components/responses/Unavailable"}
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
    "/api/v1/cameras": {
      "get": {
        "summary": "List cameras",
        "operationId": "listCameras",
        "tags": ["cameras"],
        "responses": {
          "200": {"description": "Every camera, by id", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/CameraList"}}}}
        }
      },
      "post": {
        "summary": "Register a camera",
        "operationId": "createCamera",
        "tags": ["cameras"],
        "security": [{"bearer": []}, {}],
        "requestBody": {"required": true, "content": {"application/json": {"schema": {"$ref": "#/components/schemas/CameraCreate"}}}},
        "responses": {
          "201": {
            "description": "Created",
            "headers": {"Location": {"description": "The new camera's URL", "schema": {"type": "string"}}},
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Camera"}}}
          },
          "400": {"$ref": "#/components/responses/BadRequest"},
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "409": {"$ref": "#/components/responses/Conflict"},
          "413": {"$ref": "#/components/responses/PayloadTooLarge"},
          "415": {"$ref": "#/components/responses/UnsupportedMediaType"}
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
          "404": {"$ref": "#/components/responses/NotFound"}
        }
      },
      "patch": {
        "summary": "Change some of a camera's fields",
        "operationId": "updateCamera",
        "tags": ["cameras"],
        "security": [{"bearer": []}, {}],
        "requestBody": {"required": true, "content": {
          "application/json": {"schema": {"$ref": "#/components/schemas/CameraPatch"}},
          "application/merge-patch+json": {"schema": {"$ref": "#/components/schemas/CameraPatch"}}}},
        "responses": {
          "200": {"description": "The camera after the change", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Camera"}}}},
          "400": {"$ref": "#/components/responses/BadRequest"},
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"},
          "409": {"$ref": "#/components/responses/Conflict"},
          "413": {"$ref": "#/components/responses/PayloadTooLarge"},
          "415": {"$ref": "#/components/responses/UnsupportedMediaType"}
        }
      },
      "delete": {
        "summary": "Delete a camera",
        "operationId": "deleteCamera",
        "tags": ["cameras"],
        "security": [{"bearer": []}, {}],
        "responses": {
          "204": {"description": "Deleted"},
          "401": {"$ref": "#/components/responses/Unauthorized"},
          "404": {"$ref": "#/components/responses/NotFound"}
        }
      }
    }
  },
  "components": {
    "securitySchemes": {"bearer": {"type": "http", "scheme": "bearer", "description": "The server's --api-token"}},
    "schemas": {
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
        "required": ["id", "name", "url", "enabled", "description", "created_at", "updated_at"],
        "additionalProperties": false,
        "properties": {
          "id": {"type": "integer", "minimum": 1, "description": "Assigned by the server, never reused"},
          "name": {"$ref": "#/components/schemas/CameraName"},
          "url": {"$ref": "#/components/schemas/CameraUrl"},
          "enabled": {"type": "boolean"},
          "description": {"type": "string", "maxLength": 2048},
          "created_at": {"type": "string", "format": "date-time"},
          "updated_at": {"type": "string", "format": "date-time"}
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
        "description": "rtsp://, rtsps://, http://, https:// (with a host), file:///absolute/path or file:relative/path, v4l2:///dev/videoN or /dev/videoN, an image sequence such as frames/%06d.jpg, or sim://SCENE",
        "examples": ["rtsp://192.0.2.10:554/stream1", "/dev/video0", "frames/%06d.jpg", "sim://demo"]
      },
      "CameraCreate": {
        "type": "object", "required": ["name", "url"], "additionalProperties": false,
        "properties": {
          "name": {"$ref": "#/components/schemas/CameraName"},
          "url": {"$ref": "#/components/schemas/CameraUrl"},
          "enabled": {"type": "boolean", "default": true},
          "description": {"type": "string", "maxLength": 2048, "default": ""}
        }
      },
      "CameraPatch": {
        "type": "object", "additionalProperties": false,
        "properties": {
          "name": {"$ref": "#/components/schemas/CameraName"},
          "url": {"$ref": "#/components/schemas/CameraUrl"},
          "enabled": {"type": "boolean"},
          "description": {"type": "string", "maxLength": 2048}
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
      "Unauthorized": {"description": "The API token is missing or wrong", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "NotFound": {"description": "No such resource", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "Conflict": {"description": "The name is taken", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "PayloadTooLarge": {"description": "The body is over 1 MiB", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "UnsupportedMediaType": {"description": "The body is not application/json", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}},
      "Unavailable": {"description": "Not ready", "content": {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}}
    }
  }
}
)json";

}  // namespace

const nlohmann::ordered_json& OpenApiDocument() {
  static const nlohmann::ordered_json document = [] {
    nlohmann::ordered_json doc = nlohmann::ordered_json::parse(kDocument);
    doc["info"]["version"] = engine::kVersion;
    return doc;
  }();
  return document;
}

void AddOpenApiRoute(Router* router) {
  router->Add(
      "GET", std::string(kApiPrefix) + "/openapi.json",
      [](const Request&, const PathParams&) { return JsonResponse(200, OpenApiDocument()); });
}

}  // namespace campos::api
