#include "server/live/ingest/stream_failure.hpp"

#include <algorithm>
#include <cctype>

namespace campos::server::ingest {
namespace {

bool ContainsIgnoreCase(std::string_view text, std::string_view word) {
  auto lower = [](char c) { return std::tolower(static_cast<unsigned char>(c)); };
  return std::search(text.begin(), text.end(), word.begin(), word.end(),
                     [&](char a, char b) { return lower(a) == lower(b); }) != text.end();
}

struct Pattern {
  std::string_view text;  // compared without regard to case
  StreamFailure failure;
};

// In order: the first that matches decides. The status codes come before the words, so that
// "HTTP error 404 File not found" is not_found and not decided by a later, vaguer word.
constexpr Pattern kPatterns[] = {
    // RTSP answers ("method DESCRIBE failed: 404 Not Found") and HTTP's ("HTTP error 404 ...").
    {"failed: 401", StreamFailure::kUnauthorized},
    {"failed: 403", StreamFailure::kUnauthorized},
    {"HTTP error 401", StreamFailure::kUnauthorized},
    {"HTTP error 403", StreamFailure::kUnauthorized},
    {"401 Unauthorized", StreamFailure::kUnauthorized},
    {"failed: 404", StreamFailure::kNotFound},
    {"HTTP error 404", StreamFailure::kNotFound},
    {"404 Not Found", StreamFailure::kNotFound},
    // The socket's errno, as strerror words them (ECONNREFUSED, EHOSTUNREACH, ENETUNREACH,
    // ETIMEDOUT, ECONNRESET, EPIPE) and FFmpeg's own AVERROR words.
    {"Connection refused", StreamFailure::kRefused},
    {"No route to host", StreamFailure::kNoRoute},
    {"Network is unreachable", StreamFailure::kNoRoute},
    {"Failed to resolve hostname", StreamFailure::kNoRoute},
    {"Name or service not known", StreamFailure::kNoRoute},
    {"timed out", StreamFailure::kTimeout},
    {"No such file or directory", StreamFailure::kNotFound},
    {"Server returned 404", StreamFailure::kNotFound},
    {"Server returned 401", StreamFailure::kUnauthorized},
    {"Server returned 403", StreamFailure::kUnauthorized},
    {"Connection reset by peer", StreamFailure::kClosed},
    {"Broken pipe", StreamFailure::kClosed},
    {"End of file", StreamFailure::kClosed},
    // Decoding: the demuxer or the decoder cannot make sense of the data.
    {"Could not find codec parameters", StreamFailure::kCodec},
    {"codec not found", StreamFailure::kCodec},
    {"decoder not found", StreamFailure::kCodec},
    {"Unsupported codec", StreamFailure::kCodec},
    {"Unknown codec", StreamFailure::kCodec},
    {"Failed to open codec", StreamFailure::kCodec},
    {"Invalid data found when processing input", StreamFailure::kCodec},
    {"moov atom not found", StreamFailure::kCodec},
    {"non-existing PPS", StreamFailure::kCodec},
    {"error while decoding", StreamFailure::kCodec},
    {"decode_slice_header error", StreamFailure::kCodec},
    {"no frame!", StreamFailure::kCodec},
};

}  // namespace

const char* StreamFailureName(StreamFailure failure) {
  switch (failure) {
    case StreamFailure::kRefused:
      return "refused";
    case StreamFailure::kNoRoute:
      return "no_route";
    case StreamFailure::kUnauthorized:
      return "unauthorized";
    case StreamFailure::kNotFound:
      return "not_found";
    case StreamFailure::kTimeout:
      return "timeout";
    case StreamFailure::kCodec:
      return "codec";
    case StreamFailure::kClosed:
      return "closed";
    case StreamFailure::kOther:
      return "other";
  }
  return "other";
}

const char* StreamFailureAdvice(StreamFailure failure) {
  switch (failure) {
    case StreamFailure::kRefused:
      return "connection refused: nothing accepts connections on that address and port";
    case StreamFailure::kNoRoute:
      return "the host cannot be reached: no route to it, or its name does not resolve";
    case StreamFailure::kUnauthorized:
      return "the camera refused the credentials: check the user and password in the URL";
    case StreamFailure::kNotFound:
      return "the camera has no such stream: check the path of the URL";
    case StreamFailure::kTimeout:
      return "no answer in time";
    case StreamFailure::kCodec:
      return "the stream cannot be decoded";
    case StreamFailure::kClosed:
      return "the stream ended or its connection was closed";
    case StreamFailure::kOther:
      return "the stream failed";
  }
  return "the stream failed";
}

std::optional<StreamFailure> ClassifyFfmpegLine(std::string_view line) {
  for (const Pattern& p : kPatterns) {
    if (ContainsIgnoreCase(line, p.text)) return p.failure;
  }
  return std::nullopt;
}

StreamFailure ClassifyStreamFailure(const std::vector<std::string>& lines, double elapsed_s,
                                    double timeout_s, StreamFailure fallback, std::string* cause) {
  if (cause != nullptr) cause->clear();
  for (const std::string& line : lines) {
    if (std::optional<StreamFailure> failure = ClassifyFfmpegLine(line)) {
      if (cause != nullptr) *cause = line;
      return *failure;
    }
  }
  if (timeout_s > 0 && elapsed_s >= 0.9 * timeout_s) return StreamFailure::kTimeout;
  return fallback;
}

}  // namespace campos::server::ingest
