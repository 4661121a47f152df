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

mk engine/detect/a.hpp '#include <opencv2/core.hpp>
#include "engine/status.hpp"'
mk api/x.cpp '#include <nlohmann/json.hpp>
#include "engine/detect/a.hpp"'
expect PASS "a clean tree"

mk engine/detect/a.hpp '#include <boost/asio.hpp>'
expect FAIL "engine including Boost"

mk engine/calib/a.cpp '  #  include "nlohmann/json.hpp"'
expect FAIL "engine including JSON (odd spacing)"

mk engine/a.cpp '#include <sqlite3.h>'
expect FAIL "engine including SQLite"

mk engine/track/t.cpp '#include "server/log.hpp"'
expect FAIL "engine including server/"

mk engine/calib/c.cpp '#include "engine/fuse/world.hpp"'
expect FAIL "engine sub-folder including a higher one"

mk engine/fuse/f.cpp '#include "engine/position/ground.hpp"'
expect PASS "engine sub-folder including a lower one"

mk api/a.cpp '#include <thread>'
expect FAIL "api including threads"

mk api/a.cpp '#include "server/store/sqlite.hpp"'
expect FAIL "api including server/"

mk server/live/a.cpp '#include "server/store/track_writer.hpp"
#include "server/log.hpp"
#include "api/camera.hpp"'
expect PASS "live including store/, log and api/"

mk server/live/a.cpp '#include "server/http/stream_hub.hpp"'
expect FAIL "live including http/"

mk server/live/a.cpp '#include "server/cli/config.hpp"'
expect FAIL "live including cli/"

mk server/store/a.cpp '#include "server/live/live_service.hpp"'
expect FAIL "store including live/"

mk server/store/a.cpp '#include "server/http/http_server.hpp"'
expect FAIL "store including http/"

mk server/http/a.cpp '#include "server/store/sqlite.hpp"'
expect FAIL "http including store/"

mk server/http/a.cpp '#include "server/serve.hpp"'
expect FAIL "http including serve.hpp"

mk server/cli/a.cpp '#include "server/http/http_server.hpp"
#include "server/live/live_service.hpp"'
expect PASS "cli including every room"

[ $failures -eq 0 ] || exit 1
echo "check-layers catches every violation tried"
