// RpcServer (proto/rpc_server.h): what it reads of its listening sockets, and
// that a server that accepts is left alone. Its rebuild of a server that no
// longer accepts is tested against real processes out of descriptors
// (tests/security/descriptor_exhaustion_test.cc).
#include "proto/rpc_server.h"

#include <glog/logging.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <memory>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "proto/rpc.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::ConnectToLoopback;

TEST(ListenersOn, CountsTheConnectionsNobodyHasAccepted) {
  const int listener = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(listener, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(listen(listener, 16), 0);
  socklen_t size = sizeof addr;
  ASSERT_EQ(getsockname(listener, reinterpret_cast<sockaddr*>(&addr), &size), 0);
  const int port = ntohs(addr.sin_port);

  ListenerState state = ListenersOn(port);
  EXPECT_EQ(state.listeners, 1);
  EXPECT_EQ(state.waiting, 0);
  EXPECT_GT(state.open_descriptors, 3);
  EXPECT_GE(state.descriptor_limit, state.open_descriptors);

  const int clients[] = {ConnectToLoopback(port), ConnectToLoopback(port), ConnectToLoopback(port)};
  state = ListenersOn(port);
  EXPECT_EQ(state.listeners, 1);
  EXPECT_EQ(state.waiting, 3);
  const int accepted = accept(listener, nullptr, nullptr);
  ASSERT_GE(accepted, 0);
  EXPECT_EQ(ListenersOn(port).waiting, 2);
  // The connected sockets share the port but do not listen.
  close(listener);
  EXPECT_EQ(ListenersOn(port).listeners, 0);
  close(accepted);
  for (const int fd : clients) close(fd);
}

TEST(RpcServer, ServesAndIsNotRebuiltWhileItAccepts) {
  RpcServerOptions options;
  options.listen = "127.0.0.1:0";
  options.max_request_bytes = kPeerMaxRequestBytes;
  options.check_interval = absl::Milliseconds(20);
  options.stalled_checks = 2;
  absl::StatusOr<std::unique_ptr<RpcServer>> server = RpcServer::Start(options);
  ASSERT_TRUE(server.ok()) << server.status();
  const int port = (*server)->port();
  ASSERT_GT(port, 0);
  EXPECT_EQ(ListenersOn(port).listeners, 1);
  // Connections come and go, each accepted at once.
  for (int i = 0; i < 20; ++i) {
    auto stub = grpc::health::v1::Health::NewStub(MakeChannel(absl::StrCat("127.0.0.1:", port)));
    grpc::ClientContext context;
    context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(5)));
    grpc::health::v1::HealthCheckRequest request;
    grpc::health::v1::HealthCheckResponse response;
    ASSERT_TRUE(stub->Check(&context, request, &response).ok()) << i;
    EXPECT_EQ(response.status(), grpc::health::v1::HealthCheckResponse::SERVING);
    absl::SleepFor(absl::Milliseconds(10));
  }
  EXPECT_EQ((*server)->rebuilds(), 0);
  (*server)->Shutdown(absl::ZeroDuration());
  (*server)->Shutdown(absl::ZeroDuration());  // idempotent
  EXPECT_EQ(ListenersOn(port).listeners, 0);
}

// `count` silent connections to a server that keeps `per_address` of them
// from one address and `in_all` in all: how many the server shut down (the
// client reads end of file) once it accepted them all, and whether the
// oldest is kept.
struct Cut {
  int closed = 0;
  bool oldest_kept = false;
};
Cut ConnectPastTheCaps(int per_address, int in_all, int count) {
  RpcServerOptions options;
  options.max_connections_per_address = per_address;
  options.max_connections = in_all;
  options.listen = "127.0.0.1:0";
  options.max_request_bytes = kPeerMaxRequestBytes;
  options.check_interval = absl::Milliseconds(20);
  absl::StatusOr<std::unique_ptr<RpcServer>> server = RpcServer::Start(options);
  CHECK(server.ok()) << server.status();
  std::vector<int> fds;
  for (int i = 0; i < count; ++i) fds.push_back(ConnectToLoopback((*server)->port()));
  // Reads what the server sent (its HTTP/2 settings) to the end of file, if
  // it closed the connection.
  auto closed = [](int fd) {
    char bytes[4096];
    ssize_t got = 0;
    while ((got = recv(fd, bytes, sizeof bytes, MSG_DONTWAIT)) > 0) {
    }
    return got == 0;
  };
  Cut cut;
  const int keep = std::min(options.max_connections_per_address, options.max_connections);
  for (int k = 0; k < 250 && cut.closed < count - keep; ++k) {
    absl::SleepFor(absl::Milliseconds(20));
    cut.closed = static_cast<int>(std::count_if(fds.begin(), fds.end(), closed));
  }
  absl::SleepFor(absl::Milliseconds(100));  // a few checks more: no more are cut
  cut.closed = static_cast<int>(std::count_if(fds.begin(), fds.end(), closed));
  cut.oldest_kept = !closed(fds.front());
  for (const int fd : fds) close(fd);
  return cut;
}

TEST(RpcServer, ConnectionsPastTheCapsAreShutDownTheNewestFirst) {
  const Cut per_address = ConnectPastTheCaps(4, 8192, 10);
  EXPECT_EQ(per_address.closed, 6);
  EXPECT_TRUE(per_address.oldest_kept);
  const Cut in_all = ConnectPastTheCaps(512, 3, 10);
  EXPECT_EQ(in_all.closed, 7);
  EXPECT_TRUE(in_all.oldest_kept);
}

TEST(RpcServer, AnAddressItCannotBindIsUnavailable) {
  RpcServerOptions options;
  options.listen = "127.0.0.1:notaport";
  options.max_request_bytes = kPeerMaxRequestBytes;
  absl::StatusOr<std::unique_ptr<RpcServer>> bad = RpcServer::Start(options);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kUnavailable) << bad.status();
}

}  // namespace
}  // namespace ibr
