// Tests of the common module's SHA-256 against published digests: the NIST examples of FIPS
// 180-4 (csrc.nist.gov, "SHA256.pdf" of the Cryptographic Standards and Guidelines examples)
// and, for the padding's edge cases, digests printed by Python's hashlib.sha256 (an
// independent implementation, OpenSSL's).

#include <gtest/gtest.h>

#include <string>
#include <utility>

#include "pi2kcca/common/sha256.hpp"

namespace {

// Bytes (7 i + 3) mod 256, i = 0 .. n - 1.
std::string pattern(int n) {
  std::string out;
  for (int i = 0; i < n; ++i) out += static_cast<char>((i * 7 + 3) % 256);
  return out;
}

TEST(Sha256, NistExamples) {
  EXPECT_EQ(pi2kcca::sha256_hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(pi2kcca::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(pi2kcca::sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  EXPECT_EQ(pi2kcca::sha256_hex(""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(Sha256, PaddingEdgesAgreeWithHashlib) {
  // 55 bytes leave room for the length in the last block, 56 do not; 64 fill a block; 119 and
  // 120 are the same edges one block later. Each value is hashlib.sha256(pattern(n)).hexdigest().
  const std::pair<int, const char*> cases[] = {
      {55, "e7313d333c272e639f790978283f9eb392e843d0f29b7016828bb1daa4aac70b"},
      {56, "4324d65f3c103567f5589c710bc08f8523f929a9272e3af36fc968e52abc6c27"},
      {63, "81c80242132f230c3bd41b3e63bbcff16107339549214a99614ff26664625055"},
      {64, "39e3d7b6b5d075d37d053ad89b24b41bef4f3c29760c84447cab3f3be1882241"},
      {65, "aacca6ff74fdbb296d165a45cecfa04e5127bc008770fbbdd48006f2d2fae95e"},
      {119, "9ce7368e4daf32341631b492e80359dc9f594b48453cd0dd5bf0b19279cc177e"},
      {120, "7836b787757e95e58b3ca5aec90b1b004e8deba1e50e9675af9cabf1a13a04b5"},
  };
  for (const auto& [n, digest] : cases) EXPECT_EQ(pi2kcca::sha256_hex(pattern(n)), digest) << n;
}

}  // namespace
