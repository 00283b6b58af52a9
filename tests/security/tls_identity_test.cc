// `ibr swarm init | issue` underneath: a CA, identities whose subject carries
// name and role, keys written 0600, and no CA overwritten by accident.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include "common/fs.h"
#include "common/identity.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

mode_t ModeOf(const fs::path& path) {
  struct stat st {};
  EXPECT_EQ(stat(path.c_str(), &st), 0) << path;
  return st.st_mode & 0777;
}

TEST(TlsIdentity, IssuedCertificateCarriesNameAndRoleAndItsKeyIsPrivate) {
  TempDir dir;
  ASSERT_TRUE(CreateSwarmCa(dir.path() / "ca").ok());
  EXPECT_EQ(ModeOf(dir.path() / "ca" / kCaKeyFile), 0600u);
  IssueOptions issue;
  issue.ca = dir.path() / "ca";
  issue.role = SwarmRole::kOrigin;
  issue.name = "origin-1";
  issue.out = dir.path() / "origin-1";
  ASSERT_TRUE(IssueIdentity(issue).ok());
  EXPECT_EQ(ModeOf(issue.out / kNodeKeyFile), 0600u);
  auto pem = ReadFile(issue.out / kNodeCertFile);
  ASSERT_TRUE(pem.ok());
  auto identity = IdentityFromPem(*pem);
  ASSERT_TRUE(identity.ok()) << identity.status();
  EXPECT_EQ(identity->name, "origin-1");
  EXPECT_EQ(identity->role, "origin");
  EXPECT_EQ(*ReadFile(issue.out / kCaCertFile), *ReadFile(dir.path() / "ca" / kCaCertFile));
  // No temporary file is left beside the key.
  int files = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(issue.out)) ++files;
  EXPECT_EQ(files, 3);
}

TEST(TlsIdentity, AnExistingCaIsNotOverwrittenAndBadNamesOrRolesAreRefused) {
  TempDir dir;
  ASSERT_TRUE(CreateSwarmCa(dir.path() / "ca").ok());
  EXPECT_THAT(CreateSwarmCa(dir.path() / "ca"),
              StatusIs(absl::StatusCode::kAlreadyExists, "not overwriting a CA"));
  IssueOptions issue;
  issue.ca = dir.path() / "ca";
  issue.out = dir.path() / "x";
  for (const std::string& bad :
       std::vector<std::string>{"", "Upper", "a/b", "-lead", std::string(64, 'a')}) {
    issue.name = bad;
    EXPECT_THAT(IssueIdentity(issue), StatusIs(absl::StatusCode::kInvalidArgument, "name")) << bad;
  }
  EXPECT_THAT(ParseSwarmRole("admin").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "none of tracker, origin"));
  issue.name = "ok";
  issue.ca = dir.path() / "missing";
  EXPECT_FALSE(IssueIdentity(issue).ok());
}

}  // namespace
}  // namespace ibr
