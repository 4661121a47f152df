#include "api/source_url.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <map>
#include <vector>

#include "api/camera.hpp"
#include "api/http.hpp"

namespace campos::api {
namespace {

using engine::InvalidArgument;
using engine::Result;
using engine::Status;

bool StartsWithIgnoreCase(std::string_view s, std::string_view prefix) {
  return s.size() >= prefix.size() && EqualsIgnoreCase(s.substr(0, prefix.size()), prefix);
}

// True when `path` holds a printf integer field (%d, %06d); "%%" is a literal percent sign.
bool HasIntegerField(std::string_view path) {
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (path[i] != '%') continue;
    std::size_t j = i + 1;
    if (j < path.size() && path[j] == '%') {
      i = j;
      continue;
    }
    while (j < path.size() && path[j] >= '0' && path[j] <= '9') ++j;
    if (j < path.size() && path[j] == 'd') return true;
  }
  return false;
}

// The options of a query string, in order, each once. InvalidArgument for "a" without "=", an
// empty name or a repeated one.
Result<std::map<std::string, std::string>> ParseQuery(std::string_view query) {
  std::map<std::string, std::string> options;
  for (const QueryParam& param : SplitQuery(query)) {
    std::string name(param.name);
    if (!param.has_value || name.empty()) {
      return InvalidArgument("option '" + name + (param.has_value ? "=" : "") +
                             std::string(param.value) + "' must be name=value");
    }
    if (!options.emplace(name, std::string(param.value)).second) {
      return InvalidArgument("option '" + name + "' is given twice");
    }
  }
  return options;
}

// Takes the options one by one; what is left at the end is unknown.
class Options {
 public:
  Options(std::map<std::string, std::string> options, std::string kind, std::string known)
      : options_(std::move(options)), kind_(std::move(kind)), known_(std::move(known)) {}

  Status Int(const std::string& name, int lo, int hi, int* out) {
    auto it = options_.find(name);
    if (it == options_.end()) return Status::Ok();
    const std::string& text = it->second;
    int value = 0;
    auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || end != text.data() + text.size() || value < lo || value > hi) {
      return InvalidArgument("option " + name + " must be a whole number from " +
                             std::to_string(lo) + " to " + std::to_string(hi) + ", not '" + text +
                             "'");
    }
    *out = value;
    options_.erase(it);
    return Status::Ok();
  }

  // A number in (0, hi].
  Status Positive(const std::string& name, double hi, double* out) {
    auto it = options_.find(name);
    if (it == options_.end()) return Status::Ok();
    const std::string& text = it->second;
    double value = 0;
    auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || end != text.data() + text.size() || !(value > 0) || value > hi) {
      return InvalidArgument("option " + name + " must be a number above 0 and at most " +
                             std::to_string(static_cast<int>(hi)) + ", not '" + text + "'");
    }
    *out = value;
    options_.erase(it);
    return Status::Ok();
  }

  Status Bool(const std::string& name, bool* out) {
    auto it = options_.find(name);
    if (it == options_.end()) return Status::Ok();
    const std::string& v = it->second;
    if (v == "1" || v == "true") {
      *out = true;
    } else if (v == "0" || v == "false") {
      *out = false;
    } else {
      return InvalidArgument("option " + name + " must be 1, 0, true or false, not '" + v + "'");
    }
    options_.erase(it);
    return Status::Ok();
  }

  Status Text(const std::string& name, std::string* out) {
    auto it = options_.find(name);
    if (it == options_.end()) return Status::Ok();
    if (it->second.empty()) return InvalidArgument("option " + name + " must not be empty");
    *out = it->second;
    options_.erase(it);
    return Status::Ok();
  }

  Status Pace(bool* realtime) {
    auto it = options_.find("pace");
    if (it == options_.end()) return Status::Ok();
    if (it->second == "realtime") {
      *realtime = true;
    } else if (it->second == "fast") {
      *realtime = false;
    } else {
      return InvalidArgument("option pace must be realtime or fast, not '" + it->second + "'");
    }
    options_.erase(it);
    return Status::Ok();
  }

  // InvalidArgument naming every option left.
  Status Finish() const {
    if (options_.empty()) return Status::Ok();
    std::string names;
    for (const auto& [name, value] : options_) {
      names += (names.empty() ? "'" : ", '") + name + "'";
    }
    std::string known = known_.empty() ? "none" : known_;
    return InvalidArgument(
        std::string(options_.size() == 1 ? "unknown option " : "unknown options ") + names +
        " for a " + kind_ + " source (known: " + known + ")");
  }

 private:
  std::map<std::string, std::string> options_;
  std::string kind_;
  std::string known_;
};

// Runs each check in turn; the first failure wins.
Status First(std::initializer_list<Status> statuses) {
  for (const Status& s : statuses) {
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

}  // namespace

const char* SourceKindName(SourceKind kind) {
  switch (kind) {
    case SourceKind::kRtsp:
      return "rtsp";
    case SourceKind::kHttp:
      return "http";
    case SourceKind::kV4l2:
      return "v4l2";
    case SourceKind::kFile:
      return "file";
    case SourceKind::kImageSequence:
      return "image sequence";
    case SourceKind::kSim:
      return "sim";
  }
  return "unknown";
}

Result<SourceSpec> ParseSourceUrl(std::string_view url) {
  SourceSpec spec;
  spec.url = std::string(url);
  for (std::string_view scheme : {"rtsp://", "rtsps://", "http://", "https://"}) {
    if (!StartsWithIgnoreCase(url, scheme)) continue;
    if (Status s = ValidateCameraUrl(url); !s.ok()) {
      return InvalidArgument("camera url " + s.message());
    }
    spec.kind = scheme[0] == 'r' ? SourceKind::kRtsp : SourceKind::kHttp;
    spec.location = spec.url;
    return spec;
  }

  std::size_t question = url.find('?');
  std::string_view base = url.substr(0, question);
  std::string_view query =
      question == std::string_view::npos ? std::string_view() : url.substr(question + 1);
  if (Status s = ValidateCameraUrl(base); !s.ok()) {
    return InvalidArgument("camera url " + s.message());
  }
  auto parsed = ParseQuery(query);
  if (!parsed.ok()) return parsed.status();

  if (StartsWithIgnoreCase(base, "v4l2://") || StartsWithIgnoreCase(base, "/dev/video")) {
    spec.kind = SourceKind::kV4l2;
    spec.location = std::string(base.substr(base.front() == '/' ? 0 : 7));
    Options options(std::move(parsed).value(), "v4l2", "width, height, fps");
    Status s = First({options.Int("width", 1, 16384, &spec.width),
                      options.Int("height", 1, 16384, &spec.height),
                      options.Positive("fps", 1000, &spec.fps), options.Finish()});
    if (!s.ok()) return s;
    return spec;
  }

  if (StartsWithIgnoreCase(base, "sim://")) {
    spec.kind = SourceKind::kSim;
    spec.location = std::string(base.substr(6));
    bool demo = spec.location == "demo";
    Options options(std::move(parsed).value(), demo ? "sim://demo" : "sim scene file",
                    demo ? "camera, cameras, targets" : "camera");
    Status s = options.Text("camera", &spec.sim_camera);
    if (s.ok() && demo) {
      s = First({options.Int("cameras", 1, 64, &spec.sim_cameras),
                 options.Int("targets", 0, 1000, &spec.sim_targets)});
    }
    if (s.ok()) s = options.Finish();
    if (!s.ok()) return s;
    return spec;
  }

  std::string_view path = base;
  if (StartsWithIgnoreCase(base, "file:")) {
    path = base.substr(5);
    if (path.substr(0, 2) == "//") {
      path = path.substr(2);
      if (StartsWithIgnoreCase(path, "localhost/")) path = path.substr(9);
    }
  }
  spec.location = std::string(path);
  if (HasIntegerField(path)) {
    spec.kind = SourceKind::kImageSequence;
    spec.fps = 25;
    Options options(std::move(parsed).value(), "image sequence", "fps, loop");
    Status s = First({options.Positive("fps", 1000, &spec.fps), options.Bool("loop", &spec.loop),
                      options.Finish()});
    if (!s.ok()) return s;
    return spec;
  }
  spec.kind = SourceKind::kFile;
  Options options(std::move(parsed).value(), "file", "pace, loop");
  Status s =
      First({options.Pace(&spec.realtime), options.Bool("loop", &spec.loop), options.Finish()});
  if (!s.ok()) return s;
  return spec;
}

namespace {

bool IsNetworkUrl(std::string_view url) {
  for (std::string_view scheme : {"rtsp://", "rtsps://", "http://", "https://"}) {
    if (StartsWithIgnoreCase(url, scheme)) return true;
  }
  return false;
}

// Where a network URL's user info lies: url[begin, at) is "user" or "user:password", url[at]
// is its '@'; colon is the ':' between user and password, or npos.
struct UserInfoSpan {
  std::size_t begin = 0;
  std::size_t colon = std::string_view::npos;
  std::size_t at = 0;
};

std::optional<UserInfoSpan> FindUserInfo(std::string_view url) {
  if (!IsNetworkUrl(url)) return std::nullopt;
  const std::size_t begin = url.find("://") + 3;
  const std::size_t end = std::min(url.find_first_of("/?#", begin), url.size());
  const std::size_t at = url.substr(0, end).rfind('@');
  if (at == std::string_view::npos || at < begin) return std::nullopt;
  UserInfoSpan span{.begin = begin, .at = at};
  const std::size_t colon = url.substr(0, at).find(':', begin);
  if (colon != std::string_view::npos) span.colon = colon;
  return span;
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// User info "%XX" sequences decoded (RFC 3986: a '+' is itself); a '%' not followed by two hex
// digits is kept as it is.
std::string DecodeUserInfo(std::string_view text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '%' && i + 2 < text.size() && HexValue(text[i + 1]) >= 0 &&
        HexValue(text[i + 2]) >= 0) {
      out += static_cast<char>(HexValue(text[i + 1]) * 16 + HexValue(text[i + 2]));
      i += 2;
    } else {
      out += text[i];
    }
  }
  return out;
}

// Every byte but RFC 3986's unreserved ones (letters, digits, '-', '.', '_', '~') as "%XX".
std::string EncodeUserInfo(std::string_view text, bool upper) {
  const char* digits = upper ? "0123456789ABCDEF" : "0123456789abcdef";
  std::string out;
  for (char c : text) {
    auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u) || c == '-' || c == '.' || c == '_' || c == '~') {
      out += c;
    } else {
      out += '%';
      out += digits[u >> 4];
      out += digits[u & 0xf];
    }
  }
  return out;
}

// `text` with every occurrence of `secret` (not empty) replaced by kMaskedPassword.
void ReplaceAll(std::string* text, const std::string& secret) {
  std::size_t from = 0;
  while ((from = text->find(secret, from)) != std::string::npos) {
    text->replace(from, secret.size(), kMaskedPassword);
    from += kMaskedPassword.size();
  }
}

}  // namespace

std::optional<UrlCredentials> ParseUrlCredentials(std::string_view url) {
  std::optional<UserInfoSpan> span = FindUserInfo(url);
  if (!span) return std::nullopt;
  UrlCredentials credentials;
  if (span->colon == std::string_view::npos) {
    credentials.user = std::string(url.substr(span->begin, span->at - span->begin));
  } else {
    credentials.user = std::string(url.substr(span->begin, span->colon - span->begin));
    credentials.password = std::string(url.substr(span->colon + 1, span->at - span->colon - 1));
  }
  return credentials;
}

std::string MaskCredentials(std::string_view url) {
  std::optional<UserInfoSpan> span = FindUserInfo(url);
  if (!span || span->colon == std::string_view::npos) return std::string(url);
  std::string masked(url.substr(0, span->colon + 1));
  masked += kMaskedPassword;
  masked += url.substr(span->at);
  return masked;
}

std::string MaskCredentialsInText(std::string_view text) {
  // In free text a URL also ends at white space, quotes and angle brackets.
  constexpr std::string_view kAuthorityEnd = "/?# \t\r\n'\"<>";
  std::string out;
  std::size_t copied = 0;
  std::size_t from = 0;
  while ((from = text.find("://", from)) != std::string_view::npos) {
    const std::size_t start = from + 3;
    const std::size_t end = std::min(text.find_first_of(kAuthorityEnd, start), text.size());
    const std::string_view authority = text.substr(start, end - start);
    const std::size_t at = authority.rfind('@');
    const std::size_t colon = authority.find(':');
    if (at != std::string_view::npos && colon != std::string_view::npos && colon < at) {
      out += text.substr(copied, start + colon + 1 - copied);
      out += kMaskedPassword;
      copied = start + at;
    }
    from = end;
  }
  out += text.substr(copied);
  return out;
}

std::string ScrubSecrets(std::string_view text, std::string_view url) {
  std::string scrubbed = MaskCredentialsInText(text);
  std::optional<UrlCredentials> credentials = ParseUrlCredentials(url);
  if (!credentials || !credentials->password || credentials->password->empty()) return scrubbed;
  const std::string& written = *credentials->password;
  const std::string decoded = DecodeUserInfo(written);
  std::vector<std::string> forms = {written, decoded, EncodeUserInfo(decoded, true),
                                    EncodeUserInfo(decoded, false)};
  // The longest first: a shorter form inside a longer one must not leave the rest behind.
  std::sort(forms.begin(), forms.end(), [](const std::string& a, const std::string& b) {
    return a.size() != b.size() ? a.size() > b.size() : a < b;
  });
  forms.erase(std::unique(forms.begin(), forms.end()), forms.end());
  for (const std::string& form : forms) {
    if (!form.empty()) ReplaceAll(&scrubbed, form);
  }
  return scrubbed;
}

engine::Result<std::string> MergeKeptCredentials(std::string_view sent,
                                                 std::optional<std::string_view> stored) {
  std::optional<UserInfoSpan> span = FindUserInfo(sent);
  if (!span || span->colon == std::string_view::npos ||
      sent.substr(span->colon + 1, span->at - span->colon - 1) != kMaskedPassword) {
    return std::string(sent);
  }
  std::optional<UrlCredentials> kept;
  if (stored) kept = ParseUrlCredentials(*stored);
  if (!kept || !kept->password) {
    return InvalidArgument(
        std::string("has *** for its password, which stands for the camera's stored password, "
                    "and ") +
        (stored ? "this camera has none" : "a new camera has none") + ": send the password itself");
  }
  std::string merged(sent.substr(0, span->colon + 1));
  merged += *kept->password;
  merged += sent.substr(span->at);
  return merged;
}

}  // namespace campos::api
