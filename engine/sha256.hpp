// SHA-256 as FIPS 180-4 defines it (section 6.2), written here: the engine may not use OpenSSL.
// What it is for: checking that a model file is the one its checksum names. Sha256 is a plain
// value, thread-compatible (one object per thread; no shared state).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace campos::engine {

// An incremental SHA-256: Update with the message in pieces of any size, then Finish once.
class Sha256 {
 public:
  using Digest = std::array<std::uint8_t, 32>;

  Sha256();
  void Update(std::string_view bytes);
  // The digest of everything given to Update. The object is spent afterwards (Reset to reuse).
  Digest Finish();
  void Reset();

 private:
  void Compress(const std::uint8_t* block);  // one 64-byte block into state_

  std::array<std::uint32_t, 8> state_;   // H0..H7 of FIPS 180-4, 6.2.2
  std::array<std::uint8_t, 64> buffer_;  // the message's bytes not yet compressed
  std::size_t buffered_ = 0;
  std::uint64_t length_bytes_ = 0;  // the message's length so far
};

// The SHA-256 of `bytes` as 64 lower-case hexadecimal digits.
std::string Sha256Hex(std::string_view bytes);

// True when `hex` is exactly 64 hexadecimal digits (either case): a SHA-256 written in hex.
bool IsSha256Hex(std::string_view hex);

// `hex` as 64 lower-case hex digits when it is a SHA-256 digest written in hex (either case,
// nothing else around it); nothing otherwise.
std::optional<std::string> NormaliseSha256Hex(std::string_view hex);

}  // namespace campos::engine
