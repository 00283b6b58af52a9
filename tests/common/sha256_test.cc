#include "common/sha256.h"

#include <gtest/gtest.h>

namespace ibr {
namespace {

TEST(Sha256Hex, MatchesTheFips180TestVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Sha256, IncrementalEqualsOneShot) {
  const std::string data(100000, 'x');
  Sha256 hasher;
  for (size_t i = 0; i < data.size(); i += 777)
    hasher.Update(absl::string_view(data).substr(i, 777));
  EXPECT_EQ(hasher.FinishHex(), Sha256Hex(data));
}

}  // namespace
}  // namespace ibr
