#include "common/process.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <string>
#include <vector>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::TempDir;
using ::testing::Contains;
using ::testing::HasSubstr;
using ::testing::Not;

TEST(EnvironmentWith, SetsReplacesAndUnsets) {
  setenv("IBR_PROCESS_TEST_KEEP", "1", 1);
  setenv("IBR_PROCESS_TEST_REPLACE", "old", 1);
  setenv("IBR_PROCESS_TEST_UNSET", "1", 1);
  const std::vector<std::string> env = EnvironmentWith(
      {"IBR_PROCESS_TEST_REPLACE=new", "IBR_PROCESS_TEST_NEW=2"}, {"IBR_PROCESS_TEST_UNSET"});
  EXPECT_THAT(env, Contains("IBR_PROCESS_TEST_KEEP=1"));
  EXPECT_THAT(env, Contains("IBR_PROCESS_TEST_REPLACE=new"));
  EXPECT_THAT(env, Not(Contains("IBR_PROCESS_TEST_REPLACE=old")));
  EXPECT_THAT(env, Contains("IBR_PROCESS_TEST_NEW=2"));
  EXPECT_THAT(env, Not(Contains("IBR_PROCESS_TEST_UNSET=1")));
  // A name that is a prefix of another leaves the other alone.
  EXPECT_EQ(std::count(env.begin(), env.end(), "IBR_PROCESS_TEST_KEEP=1"), 1);
  EXPECT_THAT(EnvironmentWith({}, {"IBR_PROCESS_TEST"}), Contains("IBR_PROCESS_TEST_KEEP=1"));
}

TEST(ChildProcess, RunsInTheEnvironmentItIsGiven) {
  TempDir dir;
  setenv("IBR_PROCESS_TEST_UNSET", "inherited", 1);
  ChildProcess child(
      {"/bin/sh", "-c", "echo given=$IBR_PROCESS_TEST_GIVEN unset=$IBR_PROCESS_TEST_UNSET"},
      dir / "child.log",
      EnvironmentWith({"IBR_PROCESS_TEST_GIVEN=yes"}, {"IBR_PROCESS_TEST_UNSET"}));
  EXPECT_EQ(child.Wait(30), 0);
  EXPECT_THAT(child.log(), HasSubstr("given=yes unset=\n"));
}

TEST(BusyProcesses, SpinUntilTheirBoundThenEndByThemselves) {
  BusyProcesses busy(2, 0.3);
  EXPECT_EQ(busy.count(), 2);
  EXPECT_TRUE(busy.WaitAll(60)) << "a busy process outlived its bound";
  EXPECT_FALSE(busy.all_running());
}

TEST(BusyProcesses, AreStillRunningWithinTheirBoundAndGoWithTheObject) {
  BusyProcesses busy(1, 600);
  EXPECT_TRUE(busy.all_running());
  EXPECT_FALSE(busy.WaitAll(0.05));
  // The destructor kills and reaps it: the test ends, not after 600 s.
}

}  // namespace
}  // namespace ibr
