#!/usr/bin/env bash
# Clang's thread-safety analysis must bite through engine/thread_annotations.hpp: each misuse below
# fails to compile under -Wthread-safety -Werror (and because of the analysis, not of some other
# error), and each correct use compiles. Arguments: the clang++ to use, the repository root.
set -uo pipefail
clang="$1"
root="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0

# A class with guarded state, as the server's are; each case is a function body using it.
cat > "$tmp/counter.hpp" <<'CPP'
#include "engine/thread_annotations.hpp"

class Counter {
 public:
  void Case();

 private:
  void BumpLocked() REQUIRES(mutex_) { ++count_; }
  void Flush() EXCLUDES(mutex_) {}

  campos::Mutex mutex_;
  campos::CondVar changed_;
  int count_ GUARDED_BY(mutex_) = 0;
};
CPP

expect() {  # expect PASS|FAIL description body
  local want="$1" what="$2" body="$3" got
  printf '#include "counter.hpp"\nvoid Counter::Case() {\n%s\n}\n' "$body" > "$tmp/case.cpp"
  if "$clang" -std=c++20 -fsyntax-only -Wthread-safety -Werror -I"$root" "$tmp/case.cpp" \
      > "$tmp/out" 2>&1; then
    got=PASS
  elif grep -q -- '-Werror,-Wthread-safety' "$tmp/out"; then
    got=FAIL
  else
    got="an error other than the analysis'"
  fi
  if [ "$got" != "$want" ]; then
    echo "FAILED: $what: expected $want, got $got"; cat "$tmp/out"; failures=$((failures + 1))
  else
    echo "ok: $what"
  fi
}

expect PASS "reading and writing with the lock held" \
  'campos::MutexLock lock(&mutex_); count_ = count_ + 1;'
expect FAIL "reading without the lock" 'int n = count_; (void)n;'
expect FAIL "writing without the lock" 'count_ = 1;'
expect FAIL "writing after the lock's scope ended" \
  '{ campos::MutexLock lock(&mutex_); } count_ = 1;'
expect PASS "calling a REQUIRES function with the lock held" \
  'campos::MutexLock lock(&mutex_); BumpLocked();'
expect FAIL "calling a REQUIRES function without the lock" 'BumpLocked();'
expect FAIL "calling an EXCLUDES function with the lock held" \
  'campos::MutexLock lock(&mutex_); Flush();'
expect FAIL "reading in a lambda made under the lock (a lambda is analysed on its own)" \
  'campos::MutexLock lock(&mutex_); auto read = [this] { return count_; }; (void)read;'
expect PASS "waiting on a CondVar in a loop under the lock" \
  'campos::MutexLock lock(&mutex_); while (count_ == 0) changed_.Wait(lock);'

[ $failures -eq 0 ] || exit 1
echo "the thread-safety analysis catches every misuse tried"
