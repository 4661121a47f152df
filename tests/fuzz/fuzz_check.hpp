// What the fuzz targets do when an invariant breaks (tests/fuzz/README.md).
#pragma once

#include <cstdio>
#include <string>

namespace campos::fuzz {

// Prints which target broke what, and the input (its first 4000 bytes, up to a NUL byte), then
// traps: libFuzzer reports a trap as a crash and writes the input to its crash-* file.
[[noreturn]] inline void Fail(const char* target, const std::string& what,
                              const std::string& input) {
  std::fprintf(stderr, "%s: %s\n  input (%zu bytes): %.4000s\n", target, what.c_str(), input.size(),
               input.c_str());
  __builtin_trap();
}

}  // namespace campos::fuzz
