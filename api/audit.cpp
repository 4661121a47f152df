#include "api/audit.hpp"

#include <cctype>

#include <nlohmann/json.hpp>

#include "api/source_url.hpp"

namespace campos::api {
namespace {

using nlohmann::json;

bool NamesASecret(std::string_view name) {
  std::string lower;
  for (char c : name) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (std::string_view word : {"token", "password", "secret", "key"}) {
    if (lower.find(word) != std::string::npos) return true;
  }
  return false;
}

void Redact(json* value) {
  if (value->is_string()) {
    *value = MaskCredentialsInText(value->get<std::string>());
  } else if (value->is_object()) {
    for (auto& [name, member] : value->items()) {
      if (NamesASecret(name) && !member.is_null()) {
        member = "***";
      } else {
        Redact(&member);
      }
    }
  } else if (value->is_array()) {
    for (json& item : *value) Redact(&item);
  }
}

// Cut at `limit` bytes, not inside a UTF-8 sequence.
std::string Cut(std::string text, std::size_t limit) {
  if (text.size() <= limit) return text;
  std::size_t end = limit;
  while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80) --end;
  text.resize(end);
  return text + "\xE2\x80\xA6";  // …
}

}  // namespace

std::string RedactedSummary(std::string_view body) {
  if (body.empty()) return "";
  json parsed = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (parsed.is_discarded()) return "(" + std::to_string(body.size()) + " bytes, not JSON)";
  Redact(&parsed);
  return Cut(parsed.dump(-1, ' ', false, json::error_handler_t::replace), kAuditSummaryBytes);
}

}  // namespace campos::api
