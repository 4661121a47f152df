// `campos health`: asks a running `campos serve` whether it is ready (GET /readyz) and exits 0
// when it is. The container image's HEALTHCHECK runs it, so the image needs no curl.
#pragma once

#include <string>
#include <vector>

#include "engine/status.hpp"

namespace campos::server::cli {

struct HealthTarget {
  std::string host;
  std::string port;
  std::string path = "/readyz";
  // HTTPS: the server has --tls-cert. The certificate is not verified: the check asks its own
  // process (on loopback in the image), whose certificate names the site, not 127.0.0.1.
  bool tls = false;
};

// "http://HOST:PORT/PATH" or "https://..." (PORT defaults to 80 or 443, PATH to /readyz).
engine::Result<HealthTarget> ParseHealthUrl(const std::string& url);

// Where the local `campos serve` listens, from its listen address: a wildcard host (0.0.0.0,
// ::, empty) is asked on loopback; over HTTPS when `tls` (it has --tls-cert).
engine::Result<HealthTarget> LocalHealthTarget(const std::string& listen_host, int listen_port,
                                               bool tls = false);

// 0: ready (HTTP 200); 1: not ready, not answering or too slow; 2: a usage error.
int RunHealth(const std::vector<std::string>& args);

}  // namespace campos::server::cli
