#ifndef IBR_PROTO_RPC_H_
#define IBR_PROTO_RPC_H_

#include <filesystem>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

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

// Largest request a server accepts, per service (ConfigureServer): gRPC holds
// a request whole before a handler sees it, so a server accepts no more than
// its largest honest request. Every peer request (Fetch, Holdings, Ping,
// Replicate of thousands of ids) is a few bytes to kilobytes; only the
// tracker's PublishScene carries a manifest.
inline constexpr int kPeerMaxRequestBytes = 256 << 10;
inline constexpr int kTrackerMaxRequestBytes = kMaxMessageBytes;

// A channel to `address` (host:port) with keepalive and the HTTP/2 flow-control
// settings of the transport benchmark (README, "Transport").
std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address);

// Adds reflection and grpc.health.v1.Health (serving), keepalive and limits:
// a request over `max_request_bytes` (kPeerMaxRequestBytes,
// kTrackerMaxRequestBytes) fails with RESOURCE_EXHAUSTED before it is parsed.
// Call before AddListeningPort and BuildAndStart.
void ConfigureServer(grpc::ServerBuilder& builder, int max_request_bytes);

// Builds and starts the server on `listen` (host:port; port 0 picks a free
// one). Sets `*port` to the bound port. UNAVAILABLE names the address when it
// cannot be bound.
absl::StatusOr<std::unique_ptr<grpc::Server>> StartServer(grpc::ServerBuilder& builder,
                                                          const std::string& listen, int* port);

// Writes the port as a decimal line, atomically (tests and scripts wait for it).
absl::Status WritePortFile(const std::filesystem::path& path, int port);

// Blocks SIGTERM and SIGINT in the calling thread and every thread it starts
// afterwards; call first thing in a server command. WaitForTerminationSignal()
// then returns the signal that came.
void BlockTerminationSignals();
int WaitForTerminationSignal();

// "host:port" with the host of `listen` replaced by `advertise_host` when the
// listen host is a wildcard (0.0.0.0, [::]) and the port by `port`.
std::string AdvertisedAddress(const std::string& listen, int port,
                              const std::string& advertise_host);

}  // namespace ibr

#endif  // IBR_PROTO_RPC_H_
