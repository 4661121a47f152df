// /api/v1/cameras and /api/v1/cameras/{id}: create, list, get, update, delete. A camera's url
// is shown masked (CameraToJson); a PATCH's url keeps the stored password where it says "***".
#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "api/api.hpp"
#include "api/calibration_repository.hpp"
#include "api/problem.hpp"
#include "api/source_url.hpp"
#include "engine/thread_annotations.hpp"

namespace campos::api {
namespace {

Response NoSuchCamera(std::string_view id) {
  return Problem(ProblemKind::kNotFound, "no camera with id " + std::string(id.substr(0, 32)));
}

Response InvalidFields(std::vector<FieldError> errors) {
  std::string detail = errors.front().detail;
  if (errors.size() > 1) detail += " (and " + std::to_string(errors.size() - 1) + " more)";
  return Problem(ProblemKind::kInvalidField, std::move(detail), std::move(errors));
}

// The camera list's answer for the latest revisions seen: the cameras' and the calibrations'
// (the list says which version is active for each camera).
class ListCache {
 public:
  using Key = std::pair<std::uint64_t, std::uint64_t>;
  struct Entry {
    Response response;
    std::string etag;  // empty: not cacheable
  };
  std::shared_ptr<const Entry> Find(std::optional<Key> key) const {
    if (!key) return nullptr;
    MutexLock lock(&mutex_);
    return key_ == key ? entry_ : nullptr;
  }
  void Store(Key key, std::shared_ptr<const Entry> entry) {
    MutexLock lock(&mutex_);
    key_ = key;
    entry_ = std::move(entry);
  }

 private:
  mutable Mutex mutex_;
  std::optional<Key> key_ GUARDED_BY(mutex_);
  std::shared_ptr<const Entry> entry_ GUARDED_BY(mutex_);
};

// Both revisions, or nothing when either store cannot tell (then the list is not cached).
std::optional<ListCache::Key> ListKey(const CameraRepository* cameras,
                                      const CalibrationRepository* calibrations) {
  std::optional<std::uint64_t> c = cameras->Revision();
  std::optional<std::uint64_t> k =
      calibrations == nullptr ? std::optional<std::uint64_t>(0) : calibrations->Revision();
  if (!c || !k) return std::nullopt;
  return ListCache::Key{*c, *k};
}

// A camera as the API shows it: its fields, and (when the API has the calibrations) the version
// of its active calibration, null when it has none, so that a client need not ask for a
// calibration that does not exist.
engine::Result<nlohmann::ordered_json> CameraJson(const Camera& camera,
                                                  CalibrationRepository* calibrations) {
  nlohmann::ordered_json json = CameraToJson(camera);
  if (calibrations == nullptr) return json;
  engine::Result<StoredCalibration> active = calibrations->Active(camera.id);
  if (active.ok()) {
    json["calibration_version"] = active->version;
  } else if (active.status().code() == engine::StatusCode::kNotFound) {
    json["calibration_version"] = nullptr;
  } else {
    return active.status();
  }
  return json;
}

// If-None-Match (RFC 9110 13.1.2): "*" or a list of entity tags, compared weakly.
bool IfNoneMatch(std::string_view header, std::string_view etag) {
  auto opaque = [](std::string_view tag) {
    if (tag.starts_with("W/")) tag.remove_prefix(2);
    return tag;
  };
  while (!header.empty()) {
    std::size_t comma = header.find(',');
    std::string_view tag = header.substr(0, comma);
    while (!tag.empty() && (tag.front() == ' ' || tag.front() == '\t')) tag.remove_prefix(1);
    while (!tag.empty() && (tag.back() == ' ' || tag.back() == '\t')) tag.remove_suffix(1);
    if (tag == "*" || (!tag.empty() && opaque(tag) == opaque(etag))) return true;
    if (comma == std::string_view::npos) break;
    header.remove_prefix(comma + 1);
  }
  return false;
}

// The door: a url whose source is not there is refused before anything is stored.
std::optional<Response> CheckSource(const CameraSourceChecker* sources,
                                    const std::optional<std::string>& url) {
  if (sources == nullptr || !url) return std::nullopt;
  engine::Status s = sources->Check(*url);
  if (s.ok()) return std::nullopt;
  return InvalidFields({{"/url", "url " + ScrubSecrets(s.message(), *url)}});
}

// The url a PATCH stores: the sent one, its "***" password standing for the stored camera's
// (MergeKeptCredentials). `*stored_url` is the camera's url before the patch.
std::optional<Response> MergeUrl(CameraRepository* cameras, std::int64_t id, CameraPatch* patch,
                                 std::string* stored_url) {
  engine::Result<Camera> stored = cameras->Get(id);
  if (!stored.ok()) return ProblemFromStatus(stored.status());
  engine::Result<std::string> merged = MergeKeptCredentials(*patch->url, stored->url);
  if (!merged.ok()) return InvalidFields({{"/url", "url " + merged.status().message()}});
  patch->url = *std::move(merged);
  *stored_url = std::move(stored->url);
  return std::nullopt;
}

}  // namespace

void AddCameraRoutes(Router* router, CameraRepository* cameras, CalibrationRepository* calibrations,
                     const CameraSourceChecker* sources) {
  const std::string collection = std::string(kApiPrefix) + "/cameras";
  const std::string item = collection + "/{id}";

  // The list is what dashboards poll: its body is built once per revision of the cameras and
  // served from memory until they change, with the revision as its ETag.
  auto cache = std::make_shared<ListCache>();
  router->Add(
      "GET", collection, [cameras, calibrations, cache](const Request& request, const PathParams&) {
        const std::optional<ListCache::Key> key = ListKey(cameras, calibrations);  // before List()
        std::shared_ptr<const ListCache::Entry> entry = cache->Find(key);
        if (entry == nullptr) {
          engine::Result<std::vector<Camera>> list = cameras->List();
          if (!list.ok()) return ProblemFromStatus(list.status());
          nlohmann::ordered_json items = nlohmann::ordered_json::array();
          for (const Camera& camera : *list) {
            engine::Result<nlohmann::ordered_json> json = CameraJson(camera, calibrations);
            if (!json.ok()) return ProblemFromStatus(json.status());
            items.push_back(*std::move(json));
          }
          auto built = std::make_shared<ListCache::Entry>();
          built->response = JsonResponse(200, {{"cameras", std::move(items)}});
          if (key) {
            built->etag = "W/\"cameras-" + std::to_string(key->first) + "-" +
                          std::to_string(key->second) + "\"";
            built->response.headers.emplace_back("ETag", built->etag);
            cache->Store(*key, built);
          }
          entry = std::move(built);
        }
        if (!entry->etag.empty() && IfNoneMatch(request.Header("If-None-Match"), entry->etag)) {
          Response not_modified;
          not_modified.status = 304;
          not_modified.headers.emplace_back("ETag", entry->etag);
          return not_modified;
        }
        return entry->response;
      });

  router->Add(
      "POST", collection,
      [cameras, calibrations, sources, collection](const Request& request, const PathParams&) {
        Response error;
        std::optional<nlohmann::json> body = ParseJsonBody(request, &error);
        if (!body) return error;
        std::vector<FieldError> errors;
        std::optional<CameraCreate> create = ParseCameraCreate(*body, &errors);
        if (!create) return InvalidFields(std::move(errors));
        if (auto refused = CheckSource(sources, create->url)) return std::move(*refused);
        engine::Result<Camera> camera = cameras->Create(*create);
        if (!camera.ok()) return ProblemFromStatus(camera.status());
        engine::Result<nlohmann::ordered_json> json = CameraJson(*camera, calibrations);
        if (!json.ok()) return ProblemFromStatus(json.status());
        Response response = JsonResponse(201, *json);
        response.headers.emplace_back("Location", collection + "/" + std::to_string(camera->id));
        return response;
      });

  router->Add("GET", item, [cameras, calibrations](const Request&, const PathParams& params) {
    std::optional<std::int64_t> id = ParseId(params.Get("id"));
    if (!id) return NoSuchCamera(params.Get("id"));
    engine::Result<Camera> camera = cameras->Get(*id);
    if (!camera.ok()) return ProblemFromStatus(camera.status());
    engine::Result<nlohmann::ordered_json> json = CameraJson(*camera, calibrations);
    if (!json.ok()) return ProblemFromStatus(json.status());
    return JsonResponse(200, *json);
  });

  router->Add("PATCH", item,
              [cameras, calibrations, sources](const Request& request, const PathParams& params) {
                std::optional<std::int64_t> id = ParseId(params.Get("id"));
                if (!id) return NoSuchCamera(params.Get("id"));
                Response error;
                std::optional<nlohmann::json> body = ParseJsonBody(request, &error);
                if (!body) return error;
                std::vector<FieldError> errors;
                std::optional<CameraPatch> patch = ParseCameraPatch(*body, &errors);
                if (!patch) return InvalidFields(std::move(errors));
                if (patch->url) {
                  std::string stored_url;
                  if (auto refused = MergeUrl(cameras, *id, &*patch, &stored_url)) {
                    return std::move(*refused);
                  }
                  // A url sent again unchanged (the edit form sends every field) is not what
                  // comes in at the door: a camera whose file went away can still be renamed or
                  // disabled.
                  if (stored_url != *patch->url) {
                    if (auto refused = CheckSource(sources, patch->url)) return std::move(*refused);
                  }
                }
                engine::Result<Camera> camera = cameras->Update(*id, *patch);
                if (!camera.ok()) return ProblemFromStatus(camera.status());
                engine::Result<nlohmann::ordered_json> json = CameraJson(*camera, calibrations);
                if (!json.ok()) return ProblemFromStatus(json.status());
                return JsonResponse(200, *json);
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
