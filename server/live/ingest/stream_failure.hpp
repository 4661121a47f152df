// Why a stream failed, in classes an operator can act on, from what FFmpeg says. OpenCV's FFmpeg
// backend only answers false (an open or a read failed): the cause is in FFmpeg's log, which
// ffmpeg_log.hpp captures on the thread that opens or reads. The texts are FFmpeg 5.1's (measured
// on this machine with OpenCV 4.6, docs/reliability.md lists them):
//   refused       "Connection to tcp://127.0.0.1:1?timeout=0 failed: Connection refused"
//   no_route      "... failed: No route to host", "... Network is unreachable",
//                 "Failed to resolve hostname cam.example: Name or service not known"
//   unauthorized  "method DESCRIBE failed: 401 Unauthorized" (RTSP), "HTTP error 401 ..." (and 403)
//   not_found     "method DESCRIBE failed: 404 Not Found", "HTTP error 404 ...", and a missing file
//   timeout       "... Connection timed out"; and an open or read that took its whole timeout with
//                 no word from FFmpeg (OpenCV's timeout interrupts FFmpeg silently: a server that
//                 accepts and then says nothing, an address that does not answer)
//   codec         the stream cannot be decoded: "Could not find codec parameters ...",
//                 "moov atom not found", "Invalid data found when processing input", ...
//   closed        the stream ended or the connection dropped: a read that failed at once with no
//                 word from FFmpeg (a killed server), "Connection reset by peer", end of file
//   other         anything else
// Thread-safe (pure functions).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace campos::server::ingest {

enum class StreamFailure {
  kRefused,
  kNoRoute,
  kUnauthorized,
  kNotFound,
  kTimeout,
  kCodec,
  kClosed,
  kOther,
};
inline constexpr std::size_t kStreamFailureCount = 8;
inline constexpr std::array<StreamFailure, kStreamFailureCount> kAllStreamFailures = {
    StreamFailure::kRefused,  StreamFailure::kNoRoute, StreamFailure::kUnauthorized,
    StreamFailure::kNotFound, StreamFailure::kTimeout, StreamFailure::kCodec,
    StreamFailure::kClosed,   StreamFailure::kOther};

// "refused", "no_route", "unauthorized", "not_found", "timeout", "codec", "closed", "other".
const char* StreamFailureName(StreamFailure failure);
// What the class means, in words for an operator ("nothing accepts connections on that port").
const char* StreamFailureAdvice(StreamFailure failure);

// The class one FFmpeg log line names (its message, without the "[tcp @ 0x...]" prefix), or
// nothing when it names none.
std::optional<StreamFailure> ClassifyFfmpegLine(std::string_view line);

// A failed open or read of an FFmpeg stream: the class of the first of `lines` (FFmpeg's
// warnings and errors logged during it) that names one; else timeout when it took at least 90%
// of `timeout_s`; else `fallback`. `*cause` (may be null) gets the line that decided, or empty.
StreamFailure ClassifyStreamFailure(const std::vector<std::string>& lines, double elapsed_s,
                                    double timeout_s, StreamFailure fallback,
                                    std::string* cause = nullptr);

}  // namespace campos::server::ingest
