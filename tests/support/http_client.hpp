// A small blocking HTTP/1.1 client on POSIX sockets, for integration tests: well-formed requests
// and also raw bytes (malformed, truncated, oversized), on one kept-alive connection.
#pragma once

#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace campos::testing {

struct HttpReply {
  int status = 0;
  std::map<std::string, std::string> headers;  // names in lower case
  std::string body;

  nlohmann::json Json() const { return nlohmann::json::parse(body); }
  std::string Header(const std::string& lower_name) const {
    auto it = headers.find(lower_name);
    return it == headers.end() ? "" : it->second;
  }
};

// The head of a response as it came (the status line and the header lines, without the blank
// line that ends them) into `reply`'s status and headers. False when the status line is too short
// to hold a status code.
bool ParseResponseHead(const std::string& head, HttpReply* reply);

// A whole HTTP/1.1 request as bytes: the request line, Host, `headers`, a JSON Content-Type when
// a body has none, Content-Length for a body or a POST, PATCH or PUT, then the body.
std::string FormatRequest(const std::string& method, const std::string& target,
                          const std::string& host, const std::string& body,
                          const std::vector<std::pair<std::string, std::string>>& headers);

class HttpConnection {
 public:
  explicit HttpConnection(int port, std::chrono::milliseconds timeout = std::chrono::seconds(30));
  ~HttpConnection();
  HttpConnection(const HttpConnection&) = delete;
  HttpConnection& operator=(const HttpConnection&) = delete;

  bool connected() const { return fd_ >= 0; }

  // Sends bytes as they are. False when the peer is gone.
  bool SendRaw(const std::string& bytes);
  // Reads one response (Content-Length framed, or to EOF). Empty when the connection ends first.
  // Interim 100 Continue answers are skipped unless `skip_continue` is false. The answer to a
  // HEAD (`no_body`) has headers only, whatever its Content-Length says.
  std::optional<HttpReply> ReadReply(bool skip_continue = true, bool no_body = false);
  // True when the server closes the connection (read returns 0 or a reset) within the timeout.
  bool WaitClosed();

  // A whole request with Content-Length, then its reply.
  std::optional<HttpReply> Request(
      const std::string& method, const std::string& target, const std::string& body = "",
      const std::vector<std::pair<std::string, std::string>>& headers = {});

 private:
  bool Fill();  // reads more into buffer_; false on EOF, error or timeout

  int fd_ = -1;
  std::string buffer_;
};

// One request on a fresh connection. A JSON body gets Content-Type: application/json.
HttpReply Http(int port, const std::string& method, const std::string& target,
               const std::string& body = "",
               const std::vector<std::pair<std::string, std::string>>& headers = {});

}  // namespace campos::testing
