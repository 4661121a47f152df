// The server side of TLS: an OpenSSL context made from a certificate and key file, with the
// protocol settings campos allows. Internal to server/http (http_server.cpp and its sessions):
// it brings in Asio's OpenSSL headers.
#pragma once

#include <utility>  // first: g++ 12 with C++20 needs it before Boost.Asio (std::exchange)

#include <boost/asio/ssl/context.hpp>
#include <memory>
#include <string>

#include "engine/status.hpp"
#include "server/http/http_server.hpp"

namespace campos::server::http_internal {

// What the log says about a loaded certificate (the first of the file: the server's own).
struct TlsCertificateInfo {
  std::string subject;    // "CN=campos.example"
  std::string serial;     // hexadecimal, as `openssl x509 -serial` prints it
  std::string not_after;  // "2027-03-01T12:00:00Z"
  bool expired = false;   // not_after is past
};

// A new server context for `options`' files, read now: TLS 1.2 or 1.3 only; for 1.2 only ECDHE
// key exchange with AEAD ciphers (Mozilla's "intermediate" list without its DHE suites), the
// server's order of preference; no compression, no renegotiation, no session tickets. The key
// must be unencrypted (nothing ever prompts for a passphrase) and match the certificate.
// kInvalidArgument naming the file and what is wrong with it. Thread-safe (no shared state); the
// context made is used by any number of connections at once.
engine::Result<std::shared_ptr<boost::asio::ssl::context>> MakeTlsContext(const TlsOptions& options,
                                                                          TlsCertificateInfo* info);

}  // namespace campos::server::http_internal
