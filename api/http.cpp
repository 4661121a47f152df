#include "api/http.hpp"

namespace campos::api {
namespace {

char Lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

int Hex(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (Lower(a[i]) != Lower(b[i])) return false;
  }
  return true;
}

bool TokenMatches(std::string_view offered, std::string_view token) {
  // Every byte of the token is visited whatever was offered; a length mismatch is folded in.
  std::size_t diff = offered.size() ^ token.size();
  for (std::size_t i = 0; i < token.size(); ++i) {
    const unsigned char o = i < offered.size() ? static_cast<unsigned char>(offered[i]) : 0;
    diff |= static_cast<unsigned char>(o ^ static_cast<unsigned char>(token[i]));
  }
  return diff == 0 && !token.empty();
}

std::string RedactTokens(std::string_view target) {
  std::size_t question = target.find('?');
  if (question == std::string_view::npos) return std::string(target);
  std::string out(target.substr(0, question + 1));
  std::string_view query = target.substr(question + 1);
  bool first = true;
  while (true) {
    std::size_t amp = query.find('&');
    std::string_view pair = query.substr(0, amp);
    if (!first) out += '&';
    first = false;
    std::size_t eq = pair.find('=');
    if (pair.substr(0, eq) == "token" && eq != std::string_view::npos) {
      out += "token=redacted";
    } else {
      out += pair;
    }
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return out;
}

std::optional<std::string> TargetToken(std::string_view target) {
  std::size_t question = target.find('?');
  if (question == std::string_view::npos) return std::nullopt;
  std::string_view query = target.substr(question + 1);
  while (!query.empty()) {
    std::size_t amp = query.find('&');
    std::string_view pair = query.substr(0, amp);
    std::size_t eq = pair.find('=');
    if (eq != std::string_view::npos && pair.substr(0, eq) == "token") {
      std::string value;
      bool ok = true;
      for (std::size_t i = eq + 1; i < pair.size() && ok; ++i) {
        if (pair[i] != '%') {
          value.push_back(pair[i]);
        } else if (i + 2 < pair.size() && Hex(pair[i + 1]) >= 0 && Hex(pair[i + 2]) >= 0) {
          value.push_back(static_cast<char>(Hex(pair[i + 1]) * 16 + Hex(pair[i + 2])));
          i += 2;
        } else {
          ok = false;
        }
      }
      if (ok) return value;
    }
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return std::nullopt;
}

bool BearerMatches(std::string_view authorization, std::string_view token) {
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.size() < kBearer.size() ||
      !EqualsIgnoreCase(authorization.substr(0, kBearer.size()), kBearer)) {
    return false;
  }
  return TokenMatches(authorization.substr(kBearer.size()), token);
}

std::string_view Request::Header(std::string_view name) const {
  for (const auto& [key, value] : headers) {
    if (EqualsIgnoreCase(key, name)) return value;
  }
  return {};
}

}  // namespace campos::api
