#include "common/wait_policy.h"

#include <gtest/gtest.h>

namespace ibr {
namespace {

TEST(DescribeWaitPolicy, NamesWhoSetThePolicy) {
  EXPECT_EQ(DescribeWaitPolicy("passive", nullptr, true),
            "OMP_WAIT_POLICY=passive (ibr's default)");
  // The same value from the user, or beside a spin count, is the user's.
  EXPECT_EQ(DescribeWaitPolicy("passive", nullptr, false), "OMP_WAIT_POLICY=passive");
  EXPECT_EQ(DescribeWaitPolicy("passive", "10", true), "OMP_WAIT_POLICY=passive GOMP_SPINCOUNT=10");
  EXPECT_EQ(DescribeWaitPolicy("active", nullptr, true), "OMP_WAIT_POLICY=active");
  EXPECT_EQ(DescribeWaitPolicy(nullptr, "10000", false), "GOMP_SPINCOUNT=10000");
  EXPECT_EQ(DescribeWaitPolicy(nullptr, nullptr, false), "libgomp's default (no variable set)");
}

TEST(DescribeWaitPolicy, NeverWritesAComma) {
  EXPECT_EQ(DescribeWaitPolicy("active,x", "1,000", false),
            "OMP_WAIT_POLICY=active;x GOMP_SPINCOUNT=1;000");
}

}  // namespace
}  // namespace ibr
