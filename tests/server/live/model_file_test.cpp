// The model file: read from disk with its sha256sum-style sidecar, or without one (unchecked);
// each refusal names the file. The models are the tests' tiny ONNX fixtures
// (tests/support/onnx_fixture.hpp); the installed NanoDet: tests/integration/cnn_pets_test.cpp.
#include "server/live/model_file.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/sha256.hpp"
#include "tests/support/onnx_fixture.hpp"
#include "tests/support/temp_dir.hpp"

namespace campos::server {
namespace model_file_test {

using ::testing::HasSubstr;
using ::testing::StartsWith;

void Write(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

std::string FixtureBytes() {
  testing::OnnxFixture fixture;
  fixture.outputs = testing::NanoDetShapedOutputs();
  return testing::BuildOnnxFixture(&fixture);
}

TEST(LoadModelFile, WithAMatchingSidecar) {
  testing::TempDir dir;
  const std::string path = dir.File("nanodet-g.onnx");
  const std::string bytes = FixtureBytes();
  Write(path, bytes);
  Write(path + ".sha256", engine::Sha256Hex(bytes) + "  nanodet-g.onnx\n");
  auto model = LoadModelFile(path);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  EXPECT_EQ((*model)->sha256(), engine::Sha256Hex(bytes));
  // The bare digest, and sha256sum's binary-mode line, are read as well.
  Write(path + ".sha256", engine::Sha256Hex(bytes));
  EXPECT_TRUE(LoadModelFile(path).ok());
  Write(path + ".sha256", engine::Sha256Hex(bytes) + " *nanodet-g.onnx\n");
  EXPECT_TRUE(LoadModelFile(path).ok());
}

TEST(LoadModelFile, WithoutASidecarLoadsUnchecked) {
  testing::TempDir dir;
  const std::string path = dir.File("my-detector.onnx");
  Write(path, FixtureBytes());
  auto model = LoadModelFile(path);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
}

TEST(LoadModelFile, ChecksumMismatch) {
  testing::TempDir dir;
  const std::string path = dir.File("nanodet-g.onnx");
  const std::string bytes = FixtureBytes();
  Write(path, bytes);
  const std::string other = engine::Sha256Hex("the model that was meant");
  Write(path + ".sha256", other + "  nanodet-g.onnx\n");
  auto model = LoadModelFile(path);
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.status().code(), engine::StatusCode::kDataLoss);
  EXPECT_THAT(model.status().message(), StartsWith("model file " + path + ": "));
  EXPECT_THAT(model.status().message(), HasSubstr(other));
  EXPECT_THAT(model.status().message(), HasSubstr(engine::Sha256Hex(bytes)));
  EXPECT_THAT(model.status().message(), HasSubstr(path + ".sha256"));
}

TEST(LoadModelFile, MalformedSidecar) {
  testing::TempDir dir;
  const std::string path = dir.File("nanodet-g.onnx");
  const std::string bytes = FixtureBytes();
  Write(path, bytes);
  const std::string digest = engine::Sha256Hex(bytes);
  for (const std::string& text : {std::string(""), std::string("hello\n"),
                                  digest.substr(0, 60) + "\n", digest + "x  nanodet-g.onnx\n"}) {
    Write(path + ".sha256", text);
    auto model = LoadModelFile(path);
    ASSERT_FALSE(model.ok()) << text;
    EXPECT_EQ(model.status().code(), engine::StatusCode::kInvalidArgument) << text;
    EXPECT_THAT(model.status().message(),
                StartsWith("checksum file " + path + ".sha256 is malformed"))
        << text;
  }
}

TEST(LoadModelFile, MissingNotOnnxAndNotAFile) {
  testing::TempDir dir;
  const std::string missing = dir.File("absent.onnx");
  auto absent = LoadModelFile(missing);
  ASSERT_FALSE(absent.ok());
  EXPECT_EQ(absent.status().code(), engine::StatusCode::kNotFound);
  EXPECT_THAT(absent.status().message(), HasSubstr(missing));
  EXPECT_THAT(absent.status().message(), HasSubstr("scripts/setup"));

  const std::string text = dir.File("notes.onnx");
  Write(text, "not a model at all\n");
  auto not_onnx = LoadModelFile(text);
  ASSERT_FALSE(not_onnx.ok());
  EXPECT_EQ(not_onnx.status().code(), engine::StatusCode::kInvalidArgument);
  EXPECT_THAT(not_onnx.status().message(), StartsWith("model file " + text + ": "));
  EXPECT_THAT(not_onnx.status().message(), HasSubstr("not an ONNX model"));

  auto directory = LoadModelFile(dir.path().string());
  ASSERT_FALSE(directory.ok());
  EXPECT_THAT(directory.status().message(), HasSubstr("is not a regular file"));
}

// A file whose mode forbids reading. Root reads whatever the mode, so as root (CI) the load runs
// in a child process that has dropped to the unprivileged uid 65534 ("nobody").
TEST(LoadModelFile, UnreadableFile) {
  testing::TempDir dir;
  std::filesystem::permissions(dir.path(), std::filesystem::perms::all);
  const std::string path = dir.File("locked.onnx");
  Write(path, FixtureBytes());
  std::filesystem::permissions(path, std::filesystem::perms::none);
  auto refused = [&path] {
    auto model = LoadModelFile(path);
    return !model.ok() && model.status().code() == engine::StatusCode::kUnavailable &&
           model.status().message().find(path) != std::string::npos &&
           model.status().message().find("cannot be opened") != std::string::npos;
  };
  if (::geteuid() != 0) {
    auto model = LoadModelFile(path);
    ASSERT_FALSE(model.ok());
    EXPECT_EQ(model.status().code(), engine::StatusCode::kUnavailable);
    EXPECT_THAT(model.status().message(), HasSubstr(path));
    return;
  }
  GTEST_FLAG_SET(death_test_style, "threadsafe");  // the binary's other tests leave threads
  EXPECT_EXIT(
      {
        if (::setgid(65534) != 0 || ::setuid(65534) != 0) std::_Exit(2);
        std::_Exit(refused() ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
}

TEST(DefaultModelPath, InstalledOrFromTheEnvironment) {
  const char* before = std::getenv("CAMPOS_MODEL");
  const std::string saved = before ? before : "";
  ::unsetenv("CAMPOS_MODEL");
  EXPECT_EQ(DefaultModelPath(), "/usr/local/share/campos/models/nanodet-g.onnx");
  ::setenv("CAMPOS_MODEL", "", 1);
  EXPECT_EQ(DefaultModelPath(), "/usr/local/share/campos/models/nanodet-g.onnx");
  ::setenv("CAMPOS_MODEL", "/opt/models/other.onnx", 1);
  EXPECT_EQ(DefaultModelPath(), "/opt/models/other.onnx");
  if (before) {
    ::setenv("CAMPOS_MODEL", saved.c_str(), 1);
  } else {
    ::unsetenv("CAMPOS_MODEL");
  }
}

}  // namespace model_file_test
}  // namespace campos::server
