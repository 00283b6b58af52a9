#ifndef IBR_COMMON_IDENTITY_H_
#define IBR_COMMON_IDENTITY_H_

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace ibr {

// Swarm identities (docs/security.md): a swarm CA, an ECDSA P-256 key and
// self-signed certificate, signs one key and certificate per participant; the
// certificate's subject carries its name (CN) and role (OU). No gRPC here:
// proto/rpc.cc turns the files into channel and server credentials.
//
// File layout. A CA directory holds ca.crt and ca.key (0600). An identity
// directory, what `--tls DIR` names, holds ca.crt (the swarm CA, to verify the
// other side), node.crt and node.key (0600, this participant's). node.* may be
// missing: such a client reads over TLS but has no identity.
inline constexpr char kCaCertFile[] = "ca.crt";
inline constexpr char kCaKeyFile[] = "ca.key";
inline constexpr char kNodeCertFile[] = "node.crt";
inline constexpr char kNodeKeyFile[] = "node.key";

enum class SwarmRole { kTracker, kOrigin, kPeer, kViewer };

// "tracker", "origin", "peer", "viewer".
const char* SwarmRoleName(SwarmRole role);
// INVALID_ARGUMENT naming the accepted words otherwise.
absl::StatusOr<SwarmRole> ParseSwarmRole(absl::string_view word);

// A participant's name: 1..63 of [a-z0-9-], starting with a letter or digit
// (it is also a DNS name in the certificate, which is what a fetcher checks).
absl::Status ValidateIdentityName(absl::string_view name);

// Writes a new CA (ca.key, ca.crt) into `out`; ALREADY_EXISTS if `out`
// already holds a ca.key (a CA is never overwritten by accident).
absl::Status CreateSwarmCa(const std::filesystem::path& out, int days = 3650);

struct IssueOptions {
  std::filesystem::path ca;  // a CA directory
  SwarmRole role = SwarmRole::kPeer;
  std::string name;
  std::vector<std::string> dns;  // subjectAltName DNS entries besides the name
  std::vector<std::string> ips;  // subjectAltName IP entries
  std::filesystem::path out;     // the identity directory to write
  int days = 825;
};

// Issues a key and a certificate signed by the CA: CN=name, OU=role, SAN the
// name, "localhost", 127.0.0.1 (unless ips/dns are given, then those and the
// name). Writes node.key (0600), node.crt and ca.crt into `out`, each
// atomically.
absl::Status IssueIdentity(const IssueOptions& options);

// A whole swarm's identities for a test, a demo or a bench on one machine:
// the CA in DIR/ca (created unless it is there: kept between runs) and each
// member's key and certificate in DIR/NAME, as IssueIdentity writes them.
absl::Status IssueSwarmIdentities(const std::filesystem::path& dir,
                                  const std::vector<std::pair<std::string, SwarmRole>>& members);

// Name and role as a certificate's subject carries them (CN, OU).
struct CertificateIdentity {
  std::string name;
  std::string role;  // as written; ParseSwarmRole checks it
};
absl::StatusOr<CertificateIdentity> IdentityFromPem(absl::string_view pem);

}  // namespace ibr

#endif  // IBR_COMMON_IDENTITY_H_
