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
  rm -rf "${tmp:?}/engine" "${tmp:?}/api"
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

mk api/a.cpp '#include "server/sqlite.hpp"'
expect FAIL "api including server/"

[ $failures -eq 0 ] || exit 1
echo "check-layers catches every violation tried"
