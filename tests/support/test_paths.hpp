// Paths the build knows and the tests need: the campos binary, the RTSP server fixture and
// tests/data. They are compiled into test_paths.cpp alone, so that no other file's compilation
// depends on where the checkout lies: the compiler cache (ccache) then serves every other file of
// one clone to the next. Thread-safe (constants).
#pragma once

#include <string>

namespace campos::testing {

// The `campos` executable of this build.
const std::string& CamposBinary();
// tests/support/rtsp_server, the RTSP server fixture of this build.
const std::string& RtspServerBinary();
// tests/data in the source tree, without a trailing '/'.
const std::string& TestDataDir();

}  // namespace campos::testing
