#include "api/camera.hpp"

#include <cctype>
#include <charconv>
#include <cstdio>
#include <ctime>

#include <nlohmann/json.hpp>

#include "api/source_url.hpp"
#include "engine/detect/detector.hpp"

namespace campos::api {
namespace {

using engine::InvalidArgument;
using engine::Status;

bool StartsWithIgnoreCase(std::string_view s, std::string_view prefix) {
  return s.size() >= prefix.size() && EqualsIgnoreCase(s.substr(0, prefix.size()), prefix);
}

bool IsDigits(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
  }
  return true;
}

// "/dev/video0" .. "/dev/video999".
bool IsVideoDevice(std::string_view path) {
  constexpr std::string_view kPrefix = "/dev/video";
  if (path.substr(0, kPrefix.size()) != kPrefix) return false;
  std::string_view number = path.substr(kPrefix.size());
  return IsDigits(number) && number.size() <= 3;
}

// Authority of a network URL: [userinfo@]host[:port]; host a name, IPv4 or [IPv6].
Status ValidateAuthority(std::string_view authority, std::string_view scheme) {
  std::size_t at = authority.rfind('@');
  std::string_view hostport = at == std::string_view::npos ? authority : authority.substr(at + 1);
  if (hostport.empty()) return InvalidArgument(std::string(scheme) + " URL needs a host");
  std::string_view host;
  std::string_view port;
  if (hostport.front() == '[') {
    std::size_t close = hostport.find(']');
    if (close == std::string_view::npos) return InvalidArgument("IPv6 host is missing its ']'");
    host = hostport.substr(1, close - 1);
    std::string_view rest = hostport.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') return InvalidArgument("unexpected text after the IPv6 host");
      port = rest.substr(1);
      if (port.empty()) return InvalidArgument("empty port");
    }
    for (char c : host) {
      if (!std::isxdigit(static_cast<unsigned char>(c)) && c != ':' && c != '.') {
        return InvalidArgument("invalid IPv6 host");
      }
    }
  } else {
    std::size_t colon = hostport.rfind(':');
    host = hostport.substr(0, colon);
    if (colon != std::string_view::npos) {
      port = hostport.substr(colon + 1);
      if (port.empty()) return InvalidArgument("empty port");
    }
    for (char c : host) {
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '.' && c != '_') {
        return InvalidArgument(std::string("invalid character '") + c + "' in host");
      }
    }
  }
  if (host.empty()) return InvalidArgument(std::string(scheme) + " URL needs a host");
  if (!port.empty()) {
    int value = 0;
    auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
    if (ec != std::errc() || end != port.data() + port.size() || value < 1 || value > 65535) {
      return InvalidArgument("port must be a number from 1 to 65535, not '" + std::string(port) +
                             "'");
    }
  }
  return Status::Ok();
}

constexpr std::string_view kImageExtensions[] = {".jpg",  ".jpeg", ".png", ".bmp", ".tif",
                                                 ".tiff", ".pgm",  ".ppm", ".webp"};

// "frames/%06d.jpg": exactly one %d or %0Nd field, an image extension.
bool IsImageSequence(std::string_view path) {
  std::size_t fields = 0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (path[i] != '%') continue;
    std::size_t j = i + 1;
    if (j < path.size() && path[j] == '%') {  // "%%" is a literal percent sign
      i = j;
      continue;
    }
    if (j < path.size() && path[j] == '0') ++j;
    while (j < path.size() && path[j] >= '0' && path[j] <= '9') ++j;
    if (j >= path.size() || path[j] != 'd') return false;  // any other conversion: not ours
    ++fields;
    i = j;
  }
  if (fields != 1) return false;
  for (std::string_view ext : kImageExtensions) {
    if (path.size() > ext.size() && EqualsIgnoreCase(path.substr(path.size() - ext.size()), ext)) {
      return true;
    }
  }
  return false;
}

const char kAccepted[] =
    "use rtsp://, rtsps://, http://, https://, file://, v4l2:///dev/videoN, /dev/videoN, "
    "an image sequence such as frames/%06d.jpg, or sim://SCENE";

Status ValidateFieldText(std::string_view text, std::size_t max_bytes, bool allow_newlines) {
  if (text.size() > max_bytes) {
    return InvalidArgument("must be at most " + std::to_string(max_bytes) + " bytes, not " +
                           std::to_string(text.size()));
  }
  for (char c : text) {
    auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) {
      if (allow_newlines && (c == '\n' || c == '\t')) continue;
      return InvalidArgument("must not contain control characters");
    }
  }
  return Status::Ok();
}

void CheckName(const nlohmann::json& value, std::optional<std::string>* out,
               std::vector<FieldError>* errors) {
  if (!value.is_string()) {
    errors->push_back({"/name", "name must be a string"});
    return;
  }
  const auto& name = value.get_ref<const std::string&>();
  std::size_t first = name.find_first_not_of(' ');
  if (first == std::string::npos) {
    errors->push_back({"/name", "name must not be empty"});
    return;
  }
  if (first != 0 || name.back() == ' ') {
    errors->push_back({"/name", "name must not start or end with a space"});
    return;
  }
  if (Status s = ValidateFieldText(name, kMaxCameraNameBytes, false); !s.ok()) {
    errors->push_back({"/name", "name " + s.message()});
    return;
  }
  *out = name;
}

void CheckUrl(const nlohmann::json& value, std::optional<std::string>* out,
              std::vector<FieldError>* errors) {
  if (!value.is_string()) {
    errors->push_back({"/url", "url must be a string"});
    return;
  }
  const auto& url = value.get_ref<const std::string&>();
  if (Status s = ValidateCameraUrl(url); !s.ok()) {
    errors->push_back({"/url", "url " + s.message()});
    return;
  }
  // Its options too, by the parser ingest opens it with: a camera that could never start is
  // refused here rather than stored and failing later.
  if (engine::Result<SourceSpec> spec = ParseSourceUrl(url); !spec.ok()) {
    errors->push_back({"/url", "url " + spec.status().message()});
    return;
  }
  *out = url;
}

void CheckDescription(const nlohmann::json& value, std::optional<std::string>* out,
                      std::vector<FieldError>* errors) {
  if (!value.is_string()) {
    errors->push_back({"/description", "description must be a string"});
    return;
  }
  const auto& text = value.get_ref<const std::string&>();
  if (Status s = ValidateFieldText(text, kMaxCameraDescriptionBytes, true); !s.ok()) {
    errors->push_back({"/description", "description " + s.message()});
    return;
  }
  *out = text;
}

void CheckEnabled(const nlohmann::json& value, std::optional<bool>* out,
                  std::vector<FieldError>* errors) {
  if (!value.is_boolean()) {
    errors->push_back({"/enabled", "enabled must be true or false"});
    return;
  }
  *out = value.get<bool>();
}

// Shared by create and patch: every known field checked, every other one rejected.
bool ParseFields(const nlohmann::json& body, CameraPatch* out, std::vector<FieldError>* errors) {
  if (!body.is_object()) {
    errors->push_back({"", "the body must be a JSON object"});
    return false;
  }
  std::size_t errors_before = errors->size();
  for (const auto& [key, value] : body.items()) {
    if (key == "name") {
      CheckName(value, &out->name, errors);
    } else if (key == "url") {
      CheckUrl(value, &out->url, errors);
    } else if (key == "description") {
      CheckDescription(value, &out->description, errors);
    } else if (key == "enabled") {
      CheckEnabled(value, &out->enabled, errors);
    } else if (key == "options") {
      out->options = ParseCameraOptions(value, "/options", errors);
    } else if (key == "id" || key == "created_at" || key == "updated_at") {
      errors->push_back({"/" + key, key + " is read-only"});
    } else {
      nlohmann::json quoted = key;  // JSON-escaped, so the detail is readable and safe
      errors->push_back(
          {"/" + key, "unknown field " +
                          quoted.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)});
    }
  }
  return errors->size() == errors_before;
}

}  // namespace

Status ValidateCameraUrl(std::string_view url) {
  if (url.empty()) return InvalidArgument("must not be empty");
  if (url.size() > kMaxCameraUrlBytes) {
    return InvalidArgument("must be at most " + std::to_string(kMaxCameraUrlBytes) + " bytes");
  }
  for (char c : url) {
    auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u == 0x7f)
      return InvalidArgument("must not contain spaces or control characters");
  }
  for (std::string_view scheme : {"rtsp", "rtsps", "http", "https"}) {
    std::string prefix = std::string(scheme) + "://";
    if (!StartsWithIgnoreCase(url, prefix)) continue;
    std::string_view rest = url.substr(prefix.size());
    std::size_t authority_end = rest.find_first_of("/?#");
    std::string_view authority = rest.substr(0, authority_end);
    // A '@' past the host is most often a password with a raw '/', '?' or '#', which would end
    // the host early and leave the password in the path, where no mask can tell it.
    if (authority_end != std::string_view::npos &&
        rest.find('@', authority_end) != std::string_view::npos) {
      return InvalidArgument(
          "has a '@' after its host: in a user or password write '@' as %40, '/' as %2F, '?' as "
          "%3F and '#' as %23");
    }
    return ValidateAuthority(authority, scheme);
  }
  if (StartsWithIgnoreCase(url, "file:")) {
    std::string_view path = url.substr(5);
    if (path.substr(0, 2) == "//") {
      path = path.substr(2);
      if (StartsWithIgnoreCase(path, "localhost/")) path = path.substr(9);
      if (path.empty() || path.front() != '/') {
        return InvalidArgument("file URL must be file:///absolute/path or file:relative/path");
      }
    }
    if (path.empty() || path == "/") return InvalidArgument("file URL needs a path");
    return Status::Ok();
  }
  if (StartsWithIgnoreCase(url, "v4l2://")) {
    std::string_view device = url.substr(7);
    device = device.substr(0, device.find('?'));
    if (!IsVideoDevice(device))
      return InvalidArgument("v4l2 URL must name a device: v4l2:///dev/videoN");
    return Status::Ok();
  }
  if (StartsWithIgnoreCase(url, "sim://")) {
    std::string_view scene = url.substr(6);
    if (scene.empty() || scene.front() == '?') {
      return InvalidArgument("sim URL must name a scene: sim://demo or sim://path/to/scene.json");
    }
    return Status::Ok();
  }
  std::string_view path = url.substr(0, url.find('?'));
  if (IsVideoDevice(path)) return Status::Ok();
  // An image sequence may carry options in a query string ("frames/%06d.jpg?fps=10").
  if (url.find("://") == std::string_view::npos && IsImageSequence(url.substr(0, url.find('?')))) {
    return Status::Ok();
  }
  // Named in the message only when it cannot hold credentials (no '@'): a mistyped scheme
  // ("rtsp:/admin:pw@host") is not masked by what masks URLs.
  if (url.find('@') != std::string_view::npos) {
    return InvalidArgument(std::string("is not a supported source: ") + kAccepted);
  }
  return InvalidArgument("'" + std::string(url.substr(0, 64)) +
                         "' is not a supported source: " + kAccepted);
}

std::optional<CameraCreate> ParseCameraCreate(const nlohmann::json& body,
                                              std::vector<FieldError>* errors) {
  CameraPatch fields;
  bool ok = ParseFields(body, &fields, errors);
  if (body.is_object()) {
    if (!body.contains("name")) errors->push_back({"/name", "name is required"});
    if (!body.contains("url")) errors->push_back({"/url", "url is required"});
  }
  if (!ok || !fields.name || !fields.url) return std::nullopt;
  // A new camera has no stored password for "***" to keep.
  if (engine::Result<std::string> url = MergeKeptCredentials(*fields.url, std::nullopt);
      !url.ok()) {
    errors->push_back({"/url", "url " + url.status().message()});
    return std::nullopt;
  }
  CameraCreate create;
  create.name = *fields.name;
  create.url = *fields.url;
  create.enabled = fields.enabled.value_or(true);
  create.description = fields.description.value_or("");
  create.options = fields.options.value_or(CameraOptions{});
  return create;
}

std::optional<CameraPatch> ParseCameraPatch(const nlohmann::json& body,
                                            std::vector<FieldError>* errors) {
  CameraPatch patch;
  if (!ParseFields(body, &patch, errors)) return std::nullopt;
  return patch;
}

nlohmann::ordered_json CameraToJson(const Camera& camera) {
  return {
      {"id", camera.id},
      {"name", camera.name},
      {"url", MaskCredentials(camera.url)},  // the password is write-only
      {"enabled", camera.enabled},
      {"description", camera.description},
      {"options", CameraOptionsToJson(camera.options)},
      {"created_at", FormatTimestamp(camera.created_at_ms)},
      {"updated_at", FormatTimestamp(camera.updated_at_ms)},
  };
}

nlohmann::ordered_json CameraOptionsToJson(const CameraOptions& options) {
  return {{"detector", options.detector},
          {"model", options.model},
          {"shadow", options.shadow},
          {"grey", options.grey},
          {"max_range_m", options.max_range_m},
          {"detect_fps", options.detect_fps},
          {"analysis_long_side", options.analysis_long_side}};
}

std::optional<CameraOptions> ParseCameraOptions(const nlohmann::json& value,
                                                const std::string& pointer,
                                                std::vector<FieldError>* errors) {
  if (!value.is_object()) {
    errors->push_back({pointer,
                       "options must be an object such as {\"model\": \"ours\", "
                       "\"shadow\": \"both\", \"grey\": false}"});
    return std::nullopt;
  }
  const std::size_t before = errors->size();
  CameraOptions out;
  for (const auto& [key, v] : value.items()) {
    const std::string at = pointer + "/" + key;
    if (key == "detector") {
      bool known = false;
      if (v.is_string()) {
        for (std::string_view kind : kDetectorKinds) known = known || v == kind;
      }
      if (!known) {
        errors->push_back({at, "options.detector must be \"motion\", \"cnn\" or \"hybrid\""});
      } else {
        out.detector = v.get<std::string>();
      }
    } else if (key == "model") {
      if (!v.is_string() || (v != "ours" && v != "vibe" && v != "mog2")) {
        errors->push_back({at, "options.model must be \"ours\" or \"mog2\""});
      } else {
        out.model = v.get<std::string>() == "vibe" ? "ours" : v.get<std::string>();
      }
    } else if (key == "shadow") {
      if (!v.is_string()) {
        errors->push_back({at, "options.shadow must be a string"});
      } else if (auto test = engine::detect::ParseShadowTest(v.get<std::string>()); !test.ok()) {
        errors->push_back({at, "options.shadow: " + test.status().message()});
      } else {
        out.shadow = engine::detect::ShadowTestName(*test);
      }
    } else if (key == "grey") {
      if (!v.is_boolean()) {
        errors->push_back({at, "options.grey must be true or false"});
      } else {
        out.grey = v.get<bool>();
      }
    } else if (key == "max_range_m") {
      if (!v.is_number() || !(v.get<double>() >= 0 && v.get<double>() <= kMaxCameraRangeM)) {
        errors->push_back(
            {at, "options.max_range_m must be a number of metres from 0 (no limit) to " +
                     std::to_string(static_cast<int>(kMaxCameraRangeM))});
      } else {
        out.max_range_m = v.get<double>();
      }
    } else if (key == "detect_fps") {
      if (!v.is_number() || !(v.get<double>() >= 0 && v.get<double>() <= kMaxDetectFps)) {
        errors->push_back({at,
                           "options.detect_fps must be a number of frames a second from 0 "
                           "(the detector's default) to " +
                               std::to_string(static_cast<int>(kMaxDetectFps))});
      } else {
        out.detect_fps = v.get<double>();
      }
    } else if (key == "analysis_long_side") {
      const bool whole = v.is_number_integer() || v.is_number_unsigned();
      const std::int64_t n = whole ? v.get<std::int64_t>() : -1;
      if (!whole || !(n == 0 || (n >= kMinAnalysisLongSide && n <= kMaxAnalysisLongSide))) {
        errors->push_back({at,
                           "options.analysis_long_side must be 0 (the stream's size) or a "
                           "whole number of pixels from " +
                               std::to_string(kMinAnalysisLongSide) + " to " +
                               std::to_string(kMaxAnalysisLongSide)});
      } else {
        out.analysis_long_side = static_cast<int>(n);
      }
    } else {
      nlohmann::json quoted = key;
      errors->push_back(
          {at, "unknown option " +
                   quoted.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) +
                   " (options are detector, model, shadow, grey, max_range_m, detect_fps and "
                   "analysis_long_side)"});
    }
  }
  if (errors->size() != before) return std::nullopt;
  return out;
}

std::string FormatTimestamp(std::int64_t unix_ms) {
  std::int64_t seconds = unix_ms / 1000;
  std::int64_t millis = unix_ms % 1000;
  if (millis < 0) {
    millis += 1000;
    seconds -= 1;
  }
  std::time_t t = static_cast<std::time_t>(seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                static_cast<int>(millis));
  return buffer;
}

}  // namespace campos::api
