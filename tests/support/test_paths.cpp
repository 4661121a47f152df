#include "tests/support/test_paths.hpp"

// CMake defines these for this file only (tests/support/CMakeLists.txt).
#ifndef CAMPOS_BINARY
#error "CAMPOS_BINARY is not defined"
#endif
#ifndef CAMPOS_RTSP_SERVER
#error "CAMPOS_RTSP_SERVER is not defined"
#endif
#ifndef CAMPOS_TEST_DATA
#error "CAMPOS_TEST_DATA is not defined"
#endif

namespace campos::testing {

const std::string& CamposBinary() {
  static const std::string path = CAMPOS_BINARY;
  return path;
}

const std::string& RtspServerBinary() {
  static const std::string path = CAMPOS_RTSP_SERVER;
  return path;
}

const std::string& TestDataDir() {
  static const std::string path = CAMPOS_TEST_DATA;
  return path;
}

}  // namespace campos::testing
