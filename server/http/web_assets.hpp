// The dashboard's files (web/, built by Vite and embedded in the binary by CMake), served at / and
// /assets/... Thread-safe: it only reads the embedded files.
#pragma once

#include <optional>

#include "api/http.hpp"
#include "api/router.hpp"

namespace campos::server {

// The answer for a GET of the page ("/", "/index.html") or one of its built files, or nullopt
// when the request is not for the dashboard (the API answers it). The page is never cached;
// the files under /assets/ carry a content hash in their names and are cached for a year.
std::optional<api::Response> ServeWebAsset(const api::Request& request);

}  // namespace campos::server
