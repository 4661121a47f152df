// Reading a whole file in a test. Thread-safe (no state).
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace campos::testing {

// The bytes of `path`; empty, with a test failure that names it, when it cannot be read.
inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << "cannot read " << path.string();
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace campos::testing
