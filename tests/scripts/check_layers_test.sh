#!/usr/bin/env bash
# The layer check must fail on each kind of violation, and pass on a clean tree.
set -uo pipefail
check="$1"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0

expect() {  # expect PASS|FAIL description
  local want="$1" what="$2"
  if "$check" "$tmp" > "$tmp/out" 2>&1; then got=PASS; else got=FAIL; fi
  if [ "$got" != "$want" ]; then
    echo "FAILED: $what: expected $want, got $got"; cat "$tmp/out"; failures=$((failures + 1))
  else
    echo "ok: $what"
  fi
  rm -rf "${tmp:?}/engine" "${tmp:?}/api" "${tmp:?}/server"
}

mk() { mkdir -p "$(dirname "$tmp/$1")"; printf '%s\n' "$2" > "$tmp/$1"; }

# check PASS|FAIL description [path text]...: those files alone in the tree, then the verdict.
check() {
  local want="$1" what="$2"
  shift 2
  while [ $# -gt 0 ]; do mk "$1" "$2"; shift 2; done
  expect "$want" "$what"
}

check PASS "a clean tree" \
  engine/detect/a.hpp $'#include <opencv2/core.hpp>\n#include "engine/status.hpp"' \
  api/x.cpp $'#include <nlohmann/json.hpp>\n#include "engine/detect/a.hpp"'
check FAIL "engine including Boost" engine/detect/a.hpp '#include <boost/asio.hpp>'
check FAIL "engine including JSON (odd spacing)" \
  engine/calib/a.cpp '  #  include "nlohmann/json.hpp"'
check FAIL "engine including SQLite" engine/a.cpp '#include <sqlite3.h>'
check FAIL "engine including server/" engine/track/t.cpp '#include "server/log.hpp"'
check FAIL "engine sub-folder including a higher one" \
  engine/calib/c.cpp '#include "engine/fuse/world.hpp"'
check PASS "engine sub-folder including a lower one" \
  engine/fuse/f.cpp '#include "engine/position/ground.hpp"'
check FAIL "api including threads" api/a.cpp '#include <thread>'
check FAIL "api including server/" api/a.cpp '#include "server/store/sqlite.hpp"'
check PASS "live including store/, log and api/" \
  server/live/a.cpp $'#include "server/store/track_writer.hpp"\n#include "server/log.hpp"\n#include "api/camera.hpp"'
check FAIL "live including http/" server/live/a.cpp '#include "server/http/stream_hub.hpp"'
check FAIL "live including cli/" server/live/a.cpp '#include "server/cli/config.hpp"'
check FAIL "store including live/" server/store/a.cpp '#include "server/live/live_service.hpp"'
check FAIL "store including http/" server/store/a.cpp '#include "server/http/http_server.hpp"'
check FAIL "http including store/" server/http/a.cpp '#include "server/store/sqlite.hpp"'
check FAIL "http including serve.hpp" server/http/a.cpp '#include "server/serve.hpp"'
check PASS "cli including every room" \
  server/cli/a.cpp $'#include "server/http/http_server.hpp"\n#include "server/live/live_service.hpp"'

[ $failures -eq 0 ] || exit 1
echo "check-layers catches every violation tried"
