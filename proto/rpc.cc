#include "proto/rpc.h"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <csignal>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/address.h"
#include "common/fs.h"
#include "common/identity.h"
#include "common/status.h"
#include "grpc/health/v1/health.pb.h"

namespace ibr {
namespace {

// HTTP/2 flow control: the default 64 KiB stream window makes a stream stop
// every 64 KiB for a WINDOW_UPDATE round trip; 8 MiB lets a whole image be in
// flight. BDP probing would grow it too, but only after a few round trips.
constexpr int kStreamWindowBytes = 8 << 20;
constexpr int kMaxFrameBytes = 1 << 20;
constexpr int kKeepaliveMs = 20'000;
constexpr int kKeepaliveTimeoutMs = 5'000;
// gRPC's reconnect backoff grows to 120 s by default: a tracker or peer that
// comes back (a restart, a failover target) would stay unused for minutes.
// Capped here, a channel retries a lost server at least every 2 s.
constexpr int kMaxReconnectBackoffMs = 2'000;
// A connection that has not finished its TLS and HTTP/2 handshakes in this
// long is closed (gRPC's default is 120 s): a half-open connection holds a
// descriptor, and a flood of them would hold the process's every one.
constexpr int kHandshakeTimeoutMs = 10'000;

TlsFiles* process_tls = nullptr;  // set once by UseTls, never freed
bool require_client_cert = false;

}  // namespace

absl::StatusOr<TlsFiles> LoadTlsFiles(const std::filesystem::path& dir) {
  TlsFiles tls;
  tls.dir = dir.string();
  IBR_ASSIGN_OR_RETURN(tls.ca_pem, ReadFile(dir / kCaCertFile));
  const bool has_cert = std::filesystem::exists(dir / kNodeCertFile);
  const bool has_key = std::filesystem::exists(dir / kNodeKeyFile);
  if (has_cert != has_key) {
    return absl::InvalidArgumentError(
        absl::StrCat(dir.string(), ": has ", has_cert ? kNodeCertFile : kNodeKeyFile, " without ",
                     has_cert ? kNodeKeyFile : kNodeCertFile));
  }
  std::string serial;  // of node.crt
  if (has_cert) {
    IBR_ASSIGN_OR_RETURN(tls.cert_pem, ReadFile(dir / kNodeCertFile));
    IBR_ASSIGN_OR_RETURN(tls.key_pem, ReadFile(dir / kNodeKeyFile));
    absl::StatusOr<CertificateIdentity> identity = IdentityFromPem(tls.cert_pem);
    if (!identity.ok()) {
      return Annotate(identity.status(), (dir / kNodeCertFile).string());
    }
    tls.name = identity->name;
    tls.role = identity->role;
    serial = identity->serial;
  }
  if (const std::filesystem::path crl = dir / kCrlFile; std::filesystem::exists(crl)) {
    IBR_ASSIGN_OR_RETURN(const std::string pem, ReadFile(crl));
    IBR_ASSIGN_OR_RETURN(tls.revoked, RevokedSerials(pem, tls.ca_pem, crl.string()));
    if (has_cert && tls.revoked.contains(serial)) {
      return absl::PermissionDeniedError(absl::StrCat(
          (dir / kNodeCertFile).string(), ": the certificate of '", tls.name, "' is revoked (",
          crl.string(), "): issue this node a new one (`ibr swarm issue`)"));
    }
  }
  return tls;
}

absl::Status UseTls(const std::filesystem::path& dir, bool require) {
  IBR_ASSIGN_OR_RETURN(TlsFiles tls, LoadTlsFiles(dir));
  process_tls = new TlsFiles(std::move(tls));
  require_client_cert = require;
  return absl::OkStatus();
}

const TlsFiles* ProcessTls() { return process_tls; }
bool RequireClientCert() { return require_client_cert; }

std::shared_ptr<grpc::ChannelCredentials> ChannelCredentialsFor(const TlsFiles* tls) {
  if (tls == nullptr) return grpc::InsecureChannelCredentials();
  grpc::SslCredentialsOptions options;
  options.pem_root_certs = tls->ca_pem;
  options.pem_cert_chain = tls->cert_pem;
  options.pem_private_key = tls->key_pem;
  return grpc::SslCredentials(options);
}

std::shared_ptr<grpc::ServerCredentials> ServerCredentialsFor(const TlsFiles* tls, bool require) {
  if (tls == nullptr) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions options(
      require ? GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY
              : GRPC_SSL_REQUEST_CLIENT_CERTIFICATE_AND_VERIFY);
  options.pem_root_certs = tls->ca_pem;
  options.pem_key_cert_pairs.push_back({tls->key_pem, tls->cert_pem});
  return grpc::SslServerCredentials(options);
}

namespace {

// The identity in a verified certificate of `auth`.
std::optional<CallerIdentity> IdentityOf(const std::shared_ptr<const grpc::AuthContext>& auth) {
  if (auth == nullptr || !auth->IsPeerAuthenticated()) return std::nullopt;
  const std::vector<grpc::string_ref> pem =
      auth->FindPropertyValues(GRPC_X509_PEM_CERT_PROPERTY_NAME);
  if (pem.empty()) return std::nullopt;
  absl::StatusOr<CertificateIdentity> identity =
      IdentityFromPem(absl::string_view(pem[0].data(), pem[0].size()));
  if (!identity.ok()) return std::nullopt;
  const TlsFiles* tls = ProcessTls();
  return CallerIdentity{identity->name, identity->role,
                        tls != nullptr && tls->revoked.contains(identity->serial)};
}

}  // namespace

std::optional<CallerIdentity> CallerOf(const grpc::ServerContextBase& context) {
  return IdentityOf(context.auth_context());
}

std::optional<CallerIdentity> ServerOf(const grpc::ClientContext& context) {
  return IdentityOf(context.auth_context());
}

grpc::Status RevokedStatus(const CallerIdentity& identity, absl::string_view what) {
  return {grpc::StatusCode::UNAUTHENTICATED,
          absl::StrCat(what, ": the certificate of '", ClipForMessage(identity.name, 64),
                       "' is revoked by the swarm's revocation list (crl.pem)")};
}

bool SecureCall(const grpc::ServerContextBase& context) {
  const std::shared_ptr<const grpc::AuthContext> auth = context.auth_context();
  if (auth == nullptr) return false;
  const std::vector<grpc::string_ref> type =
      auth->FindPropertyValues(GRPC_TRANSPORT_SECURITY_TYPE_PROPERTY_NAME);
  return !type.empty() && type[0] == GRPC_SSL_TRANSPORT_SECURITY_TYPE;
}

bool IsLoopbackListen(const std::string& listen) {
  const size_t colon = listen.rfind(':');
  if (colon == std::string::npos) return false;
  const std::string host = listen.substr(0, colon);
  if (host == "localhost") return true;
  in_addr v4{};
  if (inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  return host.size() > 2 && host.front() == '[' && host.back() == ']' &&
         inet_pton(AF_INET6, host.substr(1, host.size() - 2).c_str(), &v6) == 1 &&
         IN6_IS_ADDR_LOOPBACK(&v6);
}

absl::Status FromGrpc(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
}

grpc::Status ToGrpc(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address) {
  return MakeChannel(address, ChannelCredentialsFor(ProcessTls()));
}

std::shared_ptr<grpc::Channel> MakeChannelToPeer(const std::string& address,
                                                 const std::string& expected_name) {
  return MakeChannel(address, ChannelCredentialsFor(ProcessTls()),
                     ProcessTls() != nullptr ? expected_name : "");
}

std::shared_ptr<grpc::Channel> MakeChannel(
    const std::string& address, const std::shared_ptr<grpc::ChannelCredentials>& credentials,
    const std::string& expected_name) {
  grpc::ChannelArguments args;
  if (!expected_name.empty()) args.SetSslTargetNameOverride(expected_name);
  args.SetMaxReceiveMessageSize(kMaxMessageBytes);
  args.SetMaxSendMessageSize(kMaxMessageBytes);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, kKeepaliveMs);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, kKeepaliveTimeoutMs);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, kMaxReconnectBackoffMs);
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, kStreamWindowBytes);
  args.SetInt(GRPC_ARG_HTTP2_MAX_FRAME_SIZE, kMaxFrameBytes);
  // A fresh channel per call site: channels with equal arguments would
  // otherwise share one TCP connection, and a benchmark or a fetcher that
  // wants several connections would get one.
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(address, credentials, args);
}

void ConfigureServer(grpc::ServerBuilder& builder, int max_request_bytes) {
  // Server reflection describes grpc.health.v1.Health only if its descriptor
  // is linked in (gRPC C++'s built-in health service registers none, so
  // proto/grpc/health/v1/health.proto is compiled here); this keeps it.
  (void)grpc::health::v1::HealthCheckRequest::descriptor();
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  builder.SetMaxReceiveMessageSize(max_request_bytes);
  builder.SetMaxSendMessageSize(kMaxMessageBytes);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, kKeepaliveMs);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, kKeepaliveTimeoutMs);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_SERVER_HANDSHAKE_TIMEOUT_MS, kHandshakeTimeoutMs);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10'000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, kStreamWindowBytes);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_FRAME_SIZE, kMaxFrameBytes);
  // Per connection; more wait on the client's side (HTTP/2's SETTINGS).
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, kMaxStreamsPerConnection);
  // The memory the server's transports may hold for calls (requests being
  // received): past it gRPC reclaims by closing connections (GOAWAY).
  grpc::ResourceQuota quota("ibr-server");
  quota.Resize(kServerMemoryBytes);
  builder.SetResourceQuota(quota);
}

absl::StatusOr<std::unique_ptr<grpc::Server>> StartServer(grpc::ServerBuilder& builder,
                                                          const std::string& listen, int* port) {
  return StartServer(builder, listen, port, ProcessTls(), RequireClientCert());
}

absl::StatusOr<std::unique_ptr<grpc::Server>> StartServer(grpc::ServerBuilder& builder,
                                                          const std::string& listen, int* port,
                                                          const TlsFiles* tls,
                                                          bool require_client_cert) {
  if (tls == nullptr && !IsLoopbackListen(listen)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "refusing to listen on ", ClipForMessage(listen),
        " without TLS: without --tls a server is a loopback-only dev server (listen on "
        "127.0.0.1), or give --tls DIR (`ibr swarm issue`)"));
  }
  if (tls != nullptr && tls->cert_pem.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(tls->dir, ": a server needs node.crt and node.key (`ibr swarm issue`)"));
  }
  builder.AddListeningPort(listen, ServerCredentialsFor(tls, require_client_cert), port);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || *port == 0) {
    return absl::UnavailableError(
        absl::StrCat("cannot listen on ", listen, " (address in use, or not host:port?)"));
  }
  return server;
}

absl::Status WritePortFile(const std::filesystem::path& path, int port) {
  return WriteFileAtomic(path, absl::StrCat(port, "\n"));
}

void BlockTerminationSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

int WaitForTerminationSignal() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  int signal = 0;
  sigwait(&set, &signal);
  return signal;
}

std::string TerminationSignalName(int signal) { return signal == SIGTERM ? "SIGTERM" : "SIGINT"; }

std::string ServerSecurityNote() {
  const TlsFiles* tls = ProcessTls();
  if (tls == nullptr) return "no TLS: loopback-only dev mode, no identities";
  return absl::StrCat("TLS as '", tls->name, "' (", tls->role, ") of the CA in ", tls->dir,
                      RequireClientCert() ? ", client certificates required"
                                          : ", client certificates required for writes");
}

std::string AdvertisedAddress(const std::string& listen, int port,
                              const std::string& advertise_host) {
  std::string host = listen.substr(0, listen.rfind(':'));
  if (host == "0.0.0.0" || host == "[::]" || host.empty()) host = advertise_host;
  return absl::StrCat(host, ":", port);
}

}  // namespace ibr
