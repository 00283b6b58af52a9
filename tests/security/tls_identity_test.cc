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

// A certificate names only what it is asked to: loopback addresses on request.
TEST(TlsIdentity, LoopbackNamesAreInACertificateOnlyOnRequest) {
  TempDir dir;
  ASSERT_TRUE(CreateSwarmCa(dir.path() / "ca").ok());
  IssueOptions issue;
  issue.ca = dir.path() / "ca";
  issue.name = "peer-1";
  issue.dns = {"peer-1.example.net"};
  issue.out = dir.path() / "plain";
  ASSERT_TRUE(IssueIdentity(issue).ok());
  auto plain = IdentityFromPem(*ReadFile(issue.out / kNodeCertFile));
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_EQ(plain->alt_names, (std::vector<std::string>{"DNS:peer-1", "DNS:peer-1.example.net"}));
  issue.dns.clear();
  issue.loopback = true;
  issue.out = dir.path() / "loopback";
  ASSERT_TRUE(IssueIdentity(issue).ok());
  auto loopback = IdentityFromPem(*ReadFile(issue.out / kNodeCertFile));
  ASSERT_TRUE(loopback.ok()) << loopback.status();
  EXPECT_EQ(loopback->alt_names,
            (std::vector<std::string>{"DNS:peer-1", "DNS:localhost", "IP:127.0.0.1", "IP:::1"}));
}

// `ibr swarm revoke` underneath: a CRL signed by the CA, cumulative, of the
// CA's certificates only, and checked against the CA that reads it.
TEST(TlsIdentity, RevocationListsAreTheCasAndKeepWhatTheyRevoked) {
  TempDir dir;
  const fs::path ca = dir.path() / "ca", rogue = dir.path() / "rogue";
  ASSERT_TRUE(CreateSwarmCa(ca).ok());
  ASSERT_TRUE(CreateSwarmCa(rogue).ok());
  std::vector<std::string> serials;
  for (const std::string name : {"a", "b", "c"}) {
    IssueOptions issue;
    issue.ca = name == "c" ? rogue : ca;
    issue.name = name;
    issue.out = dir.path() / name;
    ASSERT_TRUE(IssueIdentity(issue).ok());
    serials.push_back(IdentityFromPem(*ReadFile(issue.out / kNodeCertFile))->serial);
  }
  EXPECT_EQ(*RevokeIdentities(ca, {dir.path() / "a" / kNodeCertFile}), 1);
  EXPECT_EQ(*RevokeIdentities(ca, {dir.path() / "b" / kNodeCertFile}), 2);
  const std::string crl = *ReadFile(ca / kCrlFile);
  const std::string ca_pem = *ReadFile(ca / kCaCertFile);
  auto revoked = RevokedSerials(crl, ca_pem, "crl.pem");
  ASSERT_TRUE(revoked.ok()) << revoked.status();
  EXPECT_EQ(*revoked, (std::set<std::string>{serials[0], serials[1]}));
  // Another CA's certificate is not revoked by this one; nor is the list
  // read by another CA.
  EXPECT_THAT(RevokeIdentities(ca, {dir.path() / "c" / kNodeCertFile}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "not a certificate issued by the CA"));
  EXPECT_THAT(RevokedSerials(crl, *ReadFile(rogue / kCaCertFile), "crl.pem").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "crl.pem: not a revocation list"));
  EXPECT_THAT(RevokedSerials("garbage", ca_pem, "crl.pem").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "crl.pem: not a PEM CRL"));
  EXPECT_EQ(*RevokedSerials(*ReadFile(ca / kCrlFile), ca_pem, "crl.pem"), *revoked);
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
