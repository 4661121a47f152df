// libFuzzer target: the live stream's client inputs (api/stream_messages.hpp). The whole input is
// given to each reader, so one corpus serves both:
//   ParseSubscribe       the input as a WebSocket subscribe message
//   ParseStreamQuery     the input as the upgrade request's query string
//   AcceptStreamRequest  GET /api/v1/stream?<input> against an API token (in the query or not)
// and every filter that parses is applied to a small fixed positions message (ToJson) and
// answered (SubscribedJson).
//
// Invariants (a broken one prints what happened, then traps):
//   - a parsed filter is well formed: cameras sorted, unique, not empty and from 1; bbox finite
//     with min <= max;
//   - ToJson and SubscribedJson write valid JSON, the positions holding exactly the targets that
//     pass the filter;
//   - a filter survives its own "subscribed" answer: the answer, read back as a subscribe
//     message, gives the same filter;
//   - AcceptStreamRequest without a token accepts exactly what ParseStreamQuery accepts, with
//     the same filter, and a refusal is a 400 or 401 problem.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "api/stream_messages.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace {

using campos::api::StreamFilter;
using nlohmann::json;

[[noreturn]] void Fail(const std::string& what, const std::string& input) {
  campos::fuzz::Fail("fuzz_stream_subscribe", what, input);
}

// Targets inside and outside typical boxes, seen by various cameras, one with values JSON cannot
// carry.
const campos::api::PositionsMessage& Positions() {
  static const campos::api::PositionsMessage message = [] {
    campos::api::PositionsMessage m;
    m.time_ms = 1'760'000'000'123;
    m.latest_capture_ms = 1'760'000'000'080;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    m.targets = {
        {7, 1.2345, 5.6789, 0.5, 0, 0.01, 0, 0.01, 1.71, {1, 3}},
        {8, -3, 2, 0, -1, 0.02, 0.001, 0.03, nan, {2}},
        {9, 10, 5, 0, 0, 0, 0, 0, 1.8, {}},
        {10, 1e9, -1e9, 1e300, -1e300, 1e-9, 0, 1e-9, 0, {1, 2, 3, 4}},
        {11, 0, 0, nan, std::numeric_limits<double>::infinity(), 0, 0, 0, 1.6, {5}},
    };
    return m;
  }();
  return message;
}

void CheckFilter(const StreamFilter& f, const char* from, const std::string& input) {
  const std::string where = std::string(" (") + from + ")";
  if (f.cameras) {
    const auto& c = *f.cameras;
    if (c.empty()) Fail("an empty camera list" + where, input);
    if (!std::is_sorted(c.begin(), c.end()) || std::adjacent_find(c.begin(), c.end()) != c.end()) {
      Fail("cameras not sorted and unique" + where, input);
    }
    if (c.front() < 1) Fail("a camera id below 1" + where, input);
  }
  if (f.bbox) {
    const auto& b = *f.bbox;
    for (double v : b) {
      if (!std::isfinite(v)) Fail("a bbox value that is not finite" + where, input);
    }
    if (b[0] > b[2] || b[1] > b[3]) Fail("a bbox with min > max" + where, input);
  }

  const std::string positions = campos::api::ToJson(Positions(), f);
  json p = json::parse(positions, nullptr, false);
  if (p.is_discarded()) Fail("ToJson wrote invalid JSON" + where + ": " + positions, input);
  std::size_t passing = 0;
  for (const auto& t : Positions().targets) passing += f.Passes(t) ? 1 : 0;
  if (!p["targets"].is_array() || p["targets"].size() != passing) {
    Fail("ToJson did not keep exactly the targets that pass" + where + ": " + positions, input);
  }

  const std::string subscribed = campos::api::SubscribedJson(1, f);
  json s = json::parse(subscribed, nullptr, false);
  if (s.is_discarded())
    Fail("SubscribedJson wrote invalid JSON" + where + ": " + subscribed, input);
  s["type"] = "subscribe";
  s.erase("time");
  auto again = campos::api::ParseSubscribe(s.dump());
  if (!again.ok()) {
    Fail("the subscribed answer does not read back" + where + ": " + again.status().message() +
             ": " + s.dump(),
         input);
  }
  if (!(*again == f)) Fail("the subscribed answer reads back as another filter" + where, input);
}

void CheckRejection(const campos::api::Response& r, const std::string& input) {
  if (r.status != 400 && r.status != 401) Fail("a refusal that is not 400 or 401", input);
  if (r.content_type != "application/problem+json" || !json::accept(r.body)) {
    Fail("a refusal that is not a problem+json: " + r.body, input);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);

  auto subscribe = campos::api::ParseSubscribe(input);
  if (subscribe.ok()) {
    CheckFilter(*subscribe, "subscribe", input);
  } else if (subscribe.status().message().empty()) {
    Fail("a refused subscribe message without a reason", input);
  }

  auto query = campos::api::ParseStreamQuery(input);
  if (query.ok()) {
    CheckFilter(*query, "query", input);
  } else if (query.status().message().empty()) {
    Fail("a refused query without a reason", input);
  }

  campos::api::Request request;
  request.method = "GET";
  request.target = std::string(campos::api::kStreamPath) + "?" + input;
  campos::api::Response rejection;
  // The query ends at a '#': AcceptStreamRequest reads what a transport would pass on.
  const std::string before_fragment = input.substr(0, input.find('#'));
  auto open = campos::api::AcceptStreamRequest(request, campos::api::Tokens{}, &rejection);
  auto expected = campos::api::ParseStreamQuery(before_fragment);
  if (open.has_value() != expected.ok()) {
    Fail("AcceptStreamRequest and ParseStreamQuery disagree", input);
  }
  if (open && !(*open == *expected)) Fail("AcceptStreamRequest gave another filter", input);
  if (!open) CheckRejection(rejection, input);

  auto guarded = campos::api::AcceptStreamRequest(request, campos::api::Tokens{"s3cret", "v1ewer"},
                                                  &rejection);
  if (!guarded) CheckRejection(rejection, input);
  return 0;
}
