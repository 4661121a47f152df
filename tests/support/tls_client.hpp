// Clients of a TLS server for tests: an HTTPS connection (OpenSSL on a blocking socket with
// timeouts) that checks the server's certificate against a test CA, sends requests or raw bytes
// and reads answers; and a WSS client (Beast). Plain C++ here. Not thread-safe: one thread uses
// one client. A TlsConnection makes its process ignore SIGPIPE.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "tests/support/http_client.hpp"

namespace campos::testing {

struct TlsClientOptions {
  std::string ca_file;                    // PEM; empty: the server's certificate is not checked
  std::string server_name = "localhost";  // sent as SNI, and the name the certificate must hold
  std::chrono::milliseconds timeout{30000};
  bool tls12_only = false;    // offer TLS 1.2 alone
  std::string tls12_ciphers;  // the TLS 1.2 suites offered (OpenSSL's list syntax); "": its default
};

class TlsConnection {
 public:
  // Connects to 127.0.0.1:port and completes the TLS handshake; connected() says whether it did.
  TlsConnection(int port, TlsClientOptions options = {});
  ~TlsConnection();
  TlsConnection(const TlsConnection&) = delete;
  TlsConnection& operator=(const TlsConnection&) = delete;

  bool connected() const;
  const std::string& error() const;  // what failed, in OpenSSL's words; "" when nothing did

  // Of the handshake: the server's certificate's serial (SerialHex's form), the protocol
  // ("TLSv1.3") and the cipher suite.
  const std::string& peer_serial() const;
  const std::string& protocol() const;
  const std::string& cipher() const;

  bool SendRaw(const std::string& bytes);
  // One answer (Content-Length framed, or to the end of the connection); nothing when the
  // connection ends first.
  std::optional<HttpReply> ReadReply();
  // A whole request ("Host: localhost", Content-Length), then its answer.
  std::optional<HttpReply> Request(
      const std::string& method, const std::string& target, const std::string& body = "",
      const std::vector<std::pair<std::string, std::string>>& headers = {});
  // True when the server ends the connection within the timeout; close_notify() then says
  // whether it sent TLS's close_notify first (a polite end) or just closed.
  bool WaitClosed();
  bool close_notify() const;

  // TLS 1.2: asks the server for a new handshake on this connection; true when it agreed.
  bool Renegotiate();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One HTTPS request on a fresh connection; status 0 and the reason in the body when the
// connection or the handshake failed.
HttpReply Https(int port, const std::string& method, const std::string& target,
                const TlsClientOptions& options, const std::string& body = "",
                const std::vector<std::pair<std::string, std::string>>& headers = {});

// A WebSocket over TLS to 127.0.0.1:port, checked against the test CA like TlsConnection.
class WssClient {
 public:
  WssClient(int port, const std::string& target, TlsClientOptions options = {});
  ~WssClient();
  WssClient(const WssClient&) = delete;
  WssClient& operator=(const WssClient&) = delete;

  bool connected() const;
  int status() const;                // of the upgrade answer: 101, or the refusal's
  const std::string& error() const;  // "" when nothing failed
  // The Strict-Transport-Security header of the upgrade answer.
  const std::string& hsts() const;

  // The next text message; nothing on timeout or once the connection ended (closed()).
  std::optional<std::string> Read(std::chrono::milliseconds timeout);
  // Reads and drops messages until the server closes; true when it did within the timeout.
  bool WaitClosed(std::chrono::milliseconds timeout);
  bool closed() const;
  int close_code() const;  // of the server's close frame; 0 without one

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace campos::testing
