#ifndef IBR_PROTO_RPC_H_
#define IBR_PROTO_RPC_H_

#include <grpcpp/grpcpp.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace ibr {

// What every ibr server and channel shares: status conversion, the channel and
// server settings (keepalive, HTTP/2 windows, message limits), reflection and
// health, the listening port, and clean shutdown on SIGTERM.

absl::Status FromGrpc(const grpc::Status& status);
grpc::Status ToGrpc(const absl::Status& status);

// Largest message either side accepts: a manifest of tens of thousands of
// images, or one chunk, fits easily.
inline constexpr int kMaxMessageBytes = 16 << 20;

// Transport security (docs/security.md). A process either runs without
// TLS (dev mode: servers bind loopback only, there are no identities) or with
// the identity directory of `--tls DIR` (common/identity.h): every channel and
// server of the process then uses TLS with the swarm CA of DIR.
struct TlsFiles {
  std::string dir;
  std::string ca_pem;
  std::string cert_pem;  // node.crt; empty for a client without an identity
  std::string key_pem;
  std::string name;  // CN and OU of node.crt, empty without one
  std::string role;
  // The serials DIR/crl.pem revokes (`ibr swarm revoke`); empty without one.
  std::set<std::string> revoked;
};
// Reads DIR/ca.crt and, if present, DIR/node.{crt,key} and DIR/crl.pem (a
// revocation list signed by the CA); errors name the file. A node.crt that
// crl.pem revokes is refused.
absl::StatusOr<TlsFiles> LoadTlsFiles(const std::filesystem::path& dir);

// Makes `dir` the process's identity (call once, before any channel or
// server is made). `require_client_cert`: this process's servers refuse
// clients without a swarm certificate (otherwise one is asked for and
// verified if presented, and reads work without one).
absl::Status UseTls(const std::filesystem::path& dir, bool require_client_cert);
// The process's identity; null in dev mode.
const TlsFiles* ProcessTls();
bool RequireClientCert();

// Credentials from `tls` (null: insecure).
std::shared_ptr<grpc::ChannelCredentials> ChannelCredentialsFor(const TlsFiles* tls);
std::shared_ptr<grpc::ServerCredentials> ServerCredentialsFor(const TlsFiles* tls,
                                                              bool require_client_cert);

// Largest request a server accepts, per service (ConfigureServer): gRPC holds
// a request whole before a handler sees it, so a server accepts no more than
// its largest honest request. Every peer request (Fetch, Holdings, Ping,
// Replicate of thousands of ids) is a few bytes to kilobytes; only the
// tracker's PublishScene carries a manifest.
inline constexpr int kPeerMaxRequestBytes = 256 << 10;
// Concurrent streams a server allows on one HTTP/2 connection.
inline constexpr int kMaxStreamsPerConnection = 100;
inline constexpr int kTrackerMaxRequestBytes = kMaxMessageBytes;
// The memory one server's connections may hold for the calls they receive
// (gRPC's ResourceQuota, ConfigureServer). gRPC receives a request whole
// before its size is checked, so without it a flood of large requests costs
// their sum; past it gRPC closes connections (GOAWAY, UNAVAILABLE to their
// callers) to get memory back. Room for four of the largest honest request.
inline constexpr size_t kServerMemoryBytes = 64 << 20;

// A channel to `address` (host:port) with keepalive and the HTTP/2 flow-control
// settings the transport benchmark tunes (docs/p2p.md), secured by the
// process's identity (ProcessTls).
std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address);
// The same with explicit credentials. With TLS and a non-empty
// `expected_name`, the server must present a swarm certificate for that name
// (a DNS name in its subjectAltName), not one for the address's host: how a
// fetcher checks that a holder is who the tracker said.
std::shared_ptr<grpc::Channel> MakeChannel(
    const std::string& address, const std::shared_ptr<grpc::ChannelCredentials>& credentials,
    const std::string& expected_name = "");
// MakeChannel with the process's credentials and `expected_name` (under TLS).
std::shared_ptr<grpc::Channel> MakeChannelToPeer(const std::string& address,
                                                 const std::string& expected_name);

// Who called, as its verified client certificate says (name = CN, role = OU).
// nullopt when the call came without a certificate or without TLS.
// `revoked`: the process's crl.pem lists the certificate; whoever checks an
// identity refuses it (RevokedStatus).
struct CallerIdentity {
  std::string name;
  std::string role;
  bool revoked = false;
};
// UNAUTHENTICATED for `what` (an rpc, or "tracker HOST:PORT"), naming the
// revoked certificate of `identity`.
grpc::Status RevokedStatus(const CallerIdentity& identity, absl::string_view what);
std::optional<CallerIdentity> CallerOf(const grpc::ServerContextBase& context);
// Whether the call came over TLS.
bool SecureCall(const grpc::ServerContextBase& context);
// Who answered a client's call, as the server's verified certificate says;
// nullopt without TLS or before the call reached a server.
std::optional<CallerIdentity> ServerOf(const grpc::ClientContext& context);

// Adds reflection and grpc.health.v1.Health (serving), keepalive and limits:
// a request over `max_request_bytes` (kPeerMaxRequestBytes,
// kTrackerMaxRequestBytes) fails with RESOURCE_EXHAUSTED before it is parsed,
// the transports hold at most kServerMemoryBytes, and a connection must
// finish its handshakes within 10 s.
// Call before AddListeningPort and BuildAndStart.
void ConfigureServer(grpc::ServerBuilder& builder, int max_request_bytes);

// Builds and starts the server on `listen` (host:port; port 0 picks a free
// one). Sets `*port` to the bound port. UNAVAILABLE names the address when it
// cannot be bound. Secured by the process's identity; without one (dev mode)
// only a loopback `listen` is accepted (INVALID_ARGUMENT says why otherwise).
absl::StatusOr<std::unique_ptr<grpc::Server>> StartServer(grpc::ServerBuilder& builder,
                                                          const std::string& listen, int* port);
// The same with explicit credentials (`tls` null: insecure, loopback only).
absl::StatusOr<std::unique_ptr<grpc::Server>> StartServer(grpc::ServerBuilder& builder,
                                                          const std::string& listen, int* port,
                                                          const TlsFiles* tls,
                                                          bool require_client_cert);
// Whether `listen`'s host is 127.0.0.0/8, ::1 or localhost.
bool IsLoopbackListen(const std::string& listen);

// Writes the port as a decimal line, atomically (tests and scripts wait for it).
absl::Status WritePortFile(const std::filesystem::path& path, int port);

// Blocks SIGTERM and SIGINT in the calling thread and every thread it starts
// afterwards; call first thing in a server command. WaitForTerminationSignal()
// then returns the signal that came.
void BlockTerminationSignals();
int WaitForTerminationSignal();
// "SIGTERM" or "SIGINT", for a server's lifecycle log.
std::string TerminationSignalName(int signal);

// What a server says at start about its transport: dev mode, or TLS with the
// process's identity and whether client certificates are required.
std::string ServerSecurityNote();

// "host:port" with the host of `listen` replaced by `advertise_host` when the
// listen host is a wildcard (0.0.0.0, [::]) and the port by `port`.
std::string AdvertisedAddress(const std::string& listen, int port,
                              const std::string& advertise_host);

}  // namespace ibr

#endif  // IBR_PROTO_RPC_H_
