#include "api/correspondence_json.hpp"

#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

namespace campos::api {
namespace {

using nlohmann::json;

// Checks that `object` has only `allowed` keys; records the others.
bool OnlyKeys(const json& object, const std::string& field, const std::set<std::string>& allowed,
              std::vector<FieldError>* errors) {
  bool ok = true;
  for (auto it = object.begin(); it != object.end(); ++it) {
    if (!allowed.count(it.key())) {
      errors->push_back({field + "/" + it.key(), "unknown field " + it.key()});
      ok = false;
    }
  }
  return ok;
}

bool ReadNumber(const json& object, const std::string& key, const std::string& field, double* out,
                std::vector<FieldError>* errors) {
  auto it = object.find(key);
  if (it == object.end()) {
    errors->push_back({field + "/" + key, key + " is required"});
    return false;
  }
  if (!it->is_number() || !std::isfinite(it->get<double>())) {
    errors->push_back({field + "/" + key, key + " must be a finite number"});
    return false;
  }
  *out = it->get<double>();
  return true;
}

bool ReadName(const json& object, const std::string& field, std::string* out,
              std::vector<FieldError>* errors) {
  auto it = object.find("name");
  if (it == object.end()) return true;
  if (!it->is_string()) {
    errors->push_back({field + "/name", "name must be a string"});
    return false;
  }
  *out = it->get<std::string>();
  return true;
}

bool ReadPixel(const json& object, const std::string& key, const std::string& field,
               Eigen::Vector2d* out, std::vector<FieldError>* errors) {
  auto it = object.find(key);
  if (it == object.end()) {
    errors->push_back({field + "/" + key, key + " is required"});
    return false;
  }
  if (!it->is_array() || it->size() != 2 || !(*it)[0].is_number() || !(*it)[1].is_number() ||
      !std::isfinite((*it)[0].get<double>()) || !std::isfinite((*it)[1].get<double>())) {
    errors->push_back({field + "/" + key, key + " must be [u, v] (pixels, finite numbers)"});
    return false;
  }
  *out = {(*it)[0].get<double>(), (*it)[1].get<double>()};
  return true;
}

}  // namespace

std::optional<std::vector<engine::calib::Correspondence>> ParseCorrespondences(
    const json& value, const std::string& field, std::vector<FieldError>* errors) {
  const std::size_t before = errors->size();
  if (!value.is_array()) {
    errors->push_back({field, "must be a list of {u, v, x, y, z, name} objects"});
    return std::nullopt;
  }
  std::vector<engine::calib::Correspondence> out;
  for (std::size_t i = 0; i < value.size(); ++i) {
    const std::string at = field + "/" + std::to_string(i);
    const json& p = value[i];
    if (!p.is_object()) {
      errors->push_back({at, "a correspondence is {u, v, x, y, z, name}: pixels and metres"});
      continue;
    }
    bool ok = OnlyKeys(p, at, {"u", "v", "x", "y", "z", "name"}, errors);
    double n[5] = {0, 0, 0, 0, 0};
    const char* keys[5] = {"u", "v", "x", "y", "z"};
    for (int k = 0; k < 5; ++k) ok = ReadNumber(p, keys[k], at, &n[k], errors) && ok;
    engine::calib::Correspondence c;
    c.name = "#" + std::to_string(i);
    ok = ReadName(p, at, &c.name, errors) && ok;
    if (!ok) continue;
    c.pixel = {n[0], n[1]};
    c.world = {n[2], n[3], n[4]};
    out.push_back(std::move(c));
  }
  if (errors->size() != before) return std::nullopt;
  return out;
}

std::optional<std::vector<engine::calib::KnownSegment>> ParseKnownSegments(
    const json& value, const std::string& field, std::vector<FieldError>* errors) {
  const std::size_t before = errors->size();
  if (!value.is_array()) {
    errors->push_back({field, "must be a list of {a_px, b_px, length_m, vertical, name} objects"});
    return std::nullopt;
  }
  std::vector<engine::calib::KnownSegment> out;
  for (std::size_t i = 0; i < value.size(); ++i) {
    const std::string at = field + "/" + std::to_string(i);
    const json& s = value[i];
    if (!s.is_object()) {
      errors->push_back({at, "a segment is {a_px, b_px, length_m, vertical, name}"});
      continue;
    }
    engine::calib::KnownSegment seg;
    seg.name = "#" + std::to_string(i);
    bool ok = OnlyKeys(s, at, {"a_px", "b_px", "length_m", "vertical", "name"}, errors);
    ok = ReadPixel(s, "a_px", at, &seg.a_px, errors) && ok;
    ok = ReadPixel(s, "b_px", at, &seg.b_px, errors) && ok;
    if (ReadNumber(s, "length_m", at, &seg.length_m, errors)) {
      if (!(seg.length_m > 0)) {
        errors->push_back({at + "/length_m", "length_m must be positive (metres)"});
        ok = false;
      }
    } else {
      ok = false;
    }
    if (auto it = s.find("vertical"); it != s.end()) {
      if (it->is_boolean()) {
        seg.vertical = it->get<bool>();
      } else {
        errors->push_back({at + "/vertical", "vertical must be true or false"});
        ok = false;
      }
    }
    ok = ReadName(s, at, &seg.name, errors) && ok;
    if (ok) out.push_back(std::move(seg));
  }
  if (errors->size() != before) return std::nullopt;
  return out;
}

}  // namespace campos::api
