// SHA-256 against the examples of FIPS 180-2 (appendix B) and NIST's long-message vector, the
// padding's edge lengths (55, 56, 63, 64, 65 and 119 bytes: one or two final blocks) against
// coreutils' sha256sum, and incremental hashing against one-shot.
#include "engine/sha256.hpp"

#include <string>

#include <gtest/gtest.h>

namespace campos::engine {
namespace {

TEST(Sha256, FipsExamples) {
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(Sha256, OneMillionA) {
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, PaddingEdges) {
  // sha256sum of n times 'a'.
  const std::pair<int, const char*> vectors[] = {
      {55, "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318"},
      {56, "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a"},
      {63, "7d3e74a05d7db15bce4ad9ec0658ea98e3f06eeecf16b4c6fff2da457ddc2f34"},
      {64, "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb"},
      {65, "635361c48bb9eab14198e76ea8ab7f1a41685d6ad62aa9146d301d4f17eb0ae0"},
      {119, "31eba51c313a5c08226adf18d4a359cfdfd8d2e816b13f4af952f7ea6584dcfb"},
  };
  for (const auto& [n, hex] : vectors) {
    EXPECT_EQ(Sha256Hex(std::string(static_cast<std::size_t>(n), 'a')), hex) << n << " bytes";
  }
}

TEST(Sha256, IncrementalEqualsOneShot) {
  std::string message;
  for (int i = 0; i < 1000; ++i) message.push_back(static_cast<char>((i * 37 + 11) & 0xff));
  const std::string whole = Sha256Hex(message);
  for (std::size_t chunk : {1u, 3u, 63u, 64u, 65u, 200u}) {
    Sha256 hash;
    for (std::size_t at = 0; at < message.size(); at += chunk) {
      hash.Update(std::string_view(message).substr(at, chunk));
    }
    std::string hex;
    for (auto byte : hash.Finish()) {
      static constexpr char kDigits[] = "0123456789abcdef";
      hex.push_back(kDigits[byte >> 4]);
      hex.push_back(kDigits[byte & 0xf]);
    }
    EXPECT_EQ(hex, whole) << "chunks of " << chunk;
  }
  // A change of one bit changes the digest.
  message[500] = static_cast<char>(message[500] ^ 1);
  EXPECT_NE(Sha256Hex(message), whole);
}

TEST(Sha256, HexForm) {
  EXPECT_TRUE(IsSha256Hex("ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"));
  EXPECT_TRUE(IsSha256Hex("BA7816BF8F01CFEA414140DE5DAE2223B00361A396177A9CB410FF61F20015AD"));
  EXPECT_FALSE(IsSha256Hex("ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015a"));
  EXPECT_FALSE(IsSha256Hex("ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad0"));
  EXPECT_FALSE(IsSha256Hex("ga7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"));
  EXPECT_FALSE(IsSha256Hex(""));
}

}  // namespace
}  // namespace campos::engine
