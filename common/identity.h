#ifndef IBR_COMMON_IDENTITY_H_
#define IBR_COMMON_IDENTITY_H_

#include <filesystem>
#include <set>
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
// The CA's revocation list: `ibr swarm revoke` writes it into the CA
// directory; copied into an identity directory, the node refuses the
// certificates it lists (proto/rpc.h, LoadTlsFiles).
inline constexpr char kCrlFile[] = "crl.pem";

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
  // Also "localhost", 127.0.0.1 and ::1: a server that clients on its own
  // machine dial by a loopback address (tests, demos, a one-host swarm).
  bool loopback = false;
  std::filesystem::path out;  // the identity directory to write
  int days = 825;
};

// Issues a key and a certificate signed by the CA: CN=name, OU=role, SAN the
// name and what `options` adds, nothing else. Writes node.key (0600),
// node.crt and ca.crt into `out`, each atomically.
absl::Status IssueIdentity(const IssueOptions& options);

// A whole swarm's identities for a test, a demo or a bench on one machine:
// the CA in DIR/ca (created unless it is there: kept between runs) and each
// member's key and certificate in DIR/NAME, as IssueIdentity writes them
// with `loopback`.
absl::Status IssueSwarmIdentities(const std::filesystem::path& dir,
                                  const std::vector<std::pair<std::string, SwarmRole>>& members);

// Name and role as a certificate's subject carries them (CN, OU).
struct CertificateIdentity {
  std::string name;
  std::string role;                    // as written; ParseSwarmRole checks it
  std::string serial;                  // hexadecimal, upper case, as a CRL lists it
  std::vector<std::string> alt_names;  // "DNS:name", "IP:127.0.0.1"
};
absl::StatusOr<CertificateIdentity> IdentityFromPem(absl::string_view pem);

// Adds the certificates in the PEM files `certs` (each issued by the CA in
// `ca`) to the CA's revocation list, CA/crl.pem: an X.509 CRL signed by
// ca.key, keeping what it revoked before, written atomically (a new one if
// there is none). INVALID_ARGUMENT naming a file that is not a certificate
// of this CA. The number of certificates it lists now.
absl::StatusOr<int> RevokeIdentities(const std::filesystem::path& ca,
                                     const std::vector<std::filesystem::path>& certs);

// The serials (as CertificateIdentity::serial) that the CRL `crl_pem` revokes,
// once its signature is checked against the CA certificate `ca_pem`;
// INVALID_ARGUMENT naming `where` if it is no CRL or not the CA's.
absl::StatusOr<std::set<std::string>> RevokedSerials(absl::string_view crl_pem,
                                                     absl::string_view ca_pem,
                                                     const std::string& where);

}  // namespace ibr

#endif  // IBR_COMMON_IDENTITY_H_
