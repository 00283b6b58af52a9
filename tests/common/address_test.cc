#include "common/address.h"

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

TEST(ValidateHostPort, TakesHostPortAndBracketedIpv6) {
  for (const char* good : {"127.0.0.1:7700", "peer0:7701", "node-3.swarm.example:443", "a_b:1",
                           "[::1]:7700", "[2001:db8::7]:80", "x:65535"}) {
    EXPECT_TRUE(ValidateHostPort(good).ok()) << good;
  }
}

TEST(ValidateHostPort, RefusesWhatIsNoDialableAddress) {
  for (const char* bad : {"", "not an address", "unix:/tmp/socket", "127.0.0.1",
                          "127.0.0.1:", "127.0.0.1:0", "127.0.0.1:99999", "127.0.0.1:7a", ":7700",
                          "[::1]", "[::1]7700", "[zz]:80", "::1:7700", "host:+80"}) {
    EXPECT_THAT(ValidateHostPort(bad), StatusIs(absl::StatusCode::kInvalidArgument, "address"))
        << bad;
  }
  EXPECT_THAT(ValidateHostPort("127.0.0.1:99999"),
              StatusIs(absl::StatusCode::kInvalidArgument, "port must be a number in 1..65535"));
}

TEST(ClipForMessage, KeepsShortTextAndCutsLongText) {
  EXPECT_EQ(ClipForMessage("corridor"), "corridor");
  const std::string huge(15 << 20, 'x');
  const std::string clipped = ClipForMessage(huge);
  EXPECT_EQ(clipped, std::string(64, 'x') + "...(15728640 bytes)");
  EXPECT_THAT(ValidateHostPort(huge).message().size(), ::testing::Lt(200u));
}

}  // namespace
}  // namespace ibr
