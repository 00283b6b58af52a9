// What tools/main.cc does before any command: `ibr` runs its OpenMP loops
// with threads that sleep when they wait (common/wait_policy.h) unless the
// user names a policy. libgomp prints the policy it read when
// OMP_DISPLAY_ENV is set, once per process image that loads it, so its
// output shows both the policy and how many times the binary started.
#include <gtest/gtest.h>

#include <string>

#include "absl/strings/str_cat.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;
using ::testing::Not;

// `ibr ARGS` with none of the variables that name a policy, then `env`
// ("NAME=value ...") set, and libgomp's report of what it read.
::ibr::testing::CommandResult RunIbrWith(const std::string& env, const std::string& args) {
  return RunCommand(absl::StrCat(
      "env -u OMP_WAIT_POLICY -u GOMP_SPINCOUNT -u IBR_WAIT_POLICY_SET OMP_DISPLAY_ENV=verbose ",
      env, " ", IbrBinary(), " ", args, " 2>&1"));
}

// How many times libgomp started in the output: once per process image.
int Starts(const std::string& output) {
  int starts = 0;
  for (size_t at = output.find("OPENMP DISPLAY ENVIRONMENT BEGIN"); at != std::string::npos;
       at = output.find("OPENMP DISPLAY ENVIRONMENT BEGIN", at + 1)) {
    ++starts;
  }
  return starts;
}

TEST(Main, RunsOpenMpWithThePassivePolicyWhereTheUserNamesNone) {
  const auto result = RunIbrWith("", "--version");
  EXPECT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr("OMP_WAIT_POLICY = 'PASSIVE'"));
  EXPECT_THAT(result.output, HasSubstr("GOMP_SPINCOUNT = '0'"));
  EXPECT_EQ(Starts(result.output), 1) << "libgomp loaded in the first image too:\n"
                                      << result.output;
  EXPECT_THAT(result.output, HasSubstr("ibr "));  // the version line, printed once
}

TEST(Main, KeepsTheArgumentsAndTheExitCodeOfTheCommand) {
  TempDir dir;
  // A flag's value reaches the command (its error names it) and the exit code is its.
  const auto refused =
      RunIbrWith("", absl::StrCat("bench render --runs 0 --out ", (dir / "out").string()));
  EXPECT_EQ(refused.exit_code, 1) << refused.output;
  EXPECT_THAT(refused.output, HasSubstr("--runs must be at least 1"));
  const auto unknown = RunIbrWith("", "bogus");
  EXPECT_EQ(unknown.exit_code, 2) << unknown.output;
  EXPECT_THAT(unknown.output, HasSubstr("unknown command 'bogus'"));
  // argv[0] as the user typed it: the program's name in its messages.
  const auto named = RunCommand(
      absl::StrCat("env -u OMP_WAIT_POLICY -u GOMP_SPINCOUNT bash -c 'exec -a ibr-renamed ",
                   IbrBinary(), " --version'"));
  EXPECT_THAT(named.output, HasSubstr("ibr-renamed 0.")) << named.output;
}

TEST(Main, LeavesThePolicyTheUserNames) {
  const auto active = RunIbrWith("OMP_WAIT_POLICY=active", "--version");
  EXPECT_EQ(active.exit_code, 0) << active.output;
  EXPECT_THAT(active.output, HasSubstr("OMP_WAIT_POLICY = 'ACTIVE'"));
  EXPECT_EQ(Starts(active.output), 1);
  const auto spin = RunIbrWith("GOMP_SPINCOUNT=12345", "--version");
  EXPECT_THAT(spin.output, HasSubstr("GOMP_SPINCOUNT = '12345'"));
  EXPECT_THAT(spin.output, Not(HasSubstr("GOMP_SPINCOUNT = '0'")));
}

TEST(Main, DoesNotStartAgainWhereIbrSetThePolicyBefore) {
  // A child of an `ibr` inherits the marker: it keeps what it was given, even
  // where the policy itself was taken out.
  const auto result = RunIbrWith("IBR_WAIT_POLICY_SET=1", "--version");
  EXPECT_EQ(result.exit_code, 0) << result.output;
  EXPECT_THAT(result.output, HasSubstr("GOMP_SPINCOUNT = '300000'"));
  EXPECT_EQ(Starts(result.output), 1);
}

}  // namespace
}  // namespace ibr
