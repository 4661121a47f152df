// /api/v1/cameras and /api/v1/cameras/{id}: create, list, get, update, delete.
#include <charconv>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/problem.hpp"

namespace campos::api {
namespace {

// Camera ids are positive 63-bit integers; anything else names no camera.
std::optional<std::int64_t> ParseId(std::string_view text) {
  std::int64_t id = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
  if (ec != std::errc() || end != text.data() + text.size() || id <= 0) return std::nullopt;
  return id;
}

Response NoSuchCamera(std::string_view id) {
  return Problem(ProblemKind::kNotFound, "no camera with id " + std::string(id.substr(0, 32)));
}

Response InvalidFields(std::vector<FieldError> errors) {
  std::string detail = errors.front().detail;
  if (errors.size() > 1) detail += " (and " + std::to_string(errors.size() - 1) + " more)";
  return Problem(ProblemKind::kInvalidField, std::move(detail), std::move(errors));
}

}  // namespace

void AddCameraRoutes(Router* router, CameraRepository* cameras) {
  const std::string collection = std::string(kApiPrefix) + "/cameras";
  const std::string item = collection + "/{id}";

  router->Add("GET", collection, [cameras](const Request&, const PathParams&) {
    engine::Result<std::vector<Camera>> list = cameras->List();
    if (!list.ok()) return ProblemFromStatus(list.status());
    nlohmann::ordered_json items = nlohmann::ordered_json::array();
    for (const Camera& camera : *list) items.push_back(CameraToJson(camera));
    return JsonResponse(200, {{"cameras", std::move(items)}});
  });

  router->Add("POST", collection, [cameras, collection](const Request& request, const PathParams&) {
    Response error;
    std::optional<nlohmann::json> body = ParseJsonBody(request, &error);
    if (!body) return error;
    std::vector<FieldError> errors;
    std::optional<CameraCreate> create = ParseCameraCreate(*body, &errors);
    if (!create) return InvalidFields(std::move(errors));
    engine::Result<Camera> camera = cameras->Create(*create);
    if (!camera.ok()) return ProblemFromStatus(camera.status());
    Response response = JsonResponse(201, CameraToJson(*camera));
    response.headers.emplace_back("Location", collection + "/" + std::to_string(camera->id));
    return response;
  });

  router->Add("GET", item, [cameras](const Request&, const PathParams& params) {
    std::optional<std::int64_t> id = ParseId(params.Get("id"));
    if (!id) return NoSuchCamera(params.Get("id"));
    engine::Result<Camera> camera = cameras->Get(*id);
    if (!camera.ok()) return ProblemFromStatus(camera.status());
    return JsonResponse(200, CameraToJson(*camera));
  });

  router->Add("PATCH", item, [cameras](const Request& request, const PathParams& params) {
    std::optional<std::int64_t> id = ParseId(params.Get("id"));
    if (!id) return NoSuchCamera(params.Get("id"));
    Response error;
    std::optional<nlohmann::json> body = ParseJsonBody(request, &error);
    if (!body) return error;
    std::vector<FieldError> errors;
    std::optional<CameraPatch> patch = ParseCameraPatch(*body, &errors);
    if (!patch) return InvalidFields(std::move(errors));
    engine::Result<Camera> camera = cameras->Update(*id, *patch);
    if (!camera.ok()) return ProblemFromStatus(camera.status());
    return JsonResponse(200, CameraToJson(*camera));
  });

  router->Add("DELETE", item, [cameras](const Request&, const PathParams& params) {
    std::optional<std::int64_t> id = ParseId(params.Get("id"));
    if (!id) return NoSuchCamera(params.Get("id"));
    if (engine::Status s = cameras->Delete(*id); !s.ok()) return ProblemFromStatus(s);
    Response response;
    response.status = 204;
    return response;
  });
}

}  // namespace campos::api
