#include "proto/rpc_server.h"

#include <arpa/inet.h>
#include <dirent.h>
#include <glog/logging.h>
#include <grpcpp/server_builder.h>
#include <malloc.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <mutex>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/status.h"
#include "proto/rpc.h"

namespace ibr {
namespace {

// A rebuild needs a few descriptors (the new listener, its epoll and wakeup
// fds); below this many free it would fail as accept did.
constexpr int kDescriptorReserve = 32;
// The old server's calls get this long once its successor listens.
constexpr absl::Duration kRebuildGrace = absl::Seconds(2);

// glibc's malloc arenas a serving process keeps (unless MALLOC_ARENA_MAX
// says otherwise). By default each thread that allocates may get one of its
// own, up to 8 per core, and memory freed in one is not reused by another:
// under a stream of large requests and short connections, a tracker's RSS
// crept up 20% in 10 minutes with the default and 1% with 2.
constexpr int kMallocArenas = 2;

// The port of `address` (IPv4 or IPv6), its IP as text into `ip`; -1 else.
int PortOf(const sockaddr_storage& address, std::string* ip) {
  char text[INET6_ADDRSTRLEN] = {};
  if (address.ss_family == AF_INET) {
    const auto* v4 = reinterpret_cast<const sockaddr_in*>(&address);
    if (ip != nullptr) inet_ntop(AF_INET, &v4->sin_addr, text, sizeof text);
    if (ip != nullptr) *ip = text;
    return ntohs(v4->sin_port);
  }
  if (address.ss_family == AF_INET6) {
    const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&address);
    if (ip != nullptr) inet_ntop(AF_INET6, &v6->sin6_addr, text, sizeof text);
    if (ip != nullptr) *ip = text;
    return ntohs(v6->sin6_port);
  }
  return -1;
}

// The inode of `fd`'s socket; 0 if it is not a socket.
unsigned long SocketInode(int fd) {
  struct stat info {};
  return fstat(fd, &info) == 0 && S_ISSOCK(info.st_mode) ? info.st_ino : 0;
}

}  // namespace

ListenerState ListenersOn(int port) {
  ListenerState state;
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) == 0) {
    state.descriptor_limit = static_cast<int>(std::min<rlim_t>(limit.rlim_cur, 1 << 30));
  }
  DIR* dir = opendir("/proc/self/fd");
  if (dir == nullptr) return state;
  while (const dirent* entry = readdir(dir)) {
    int fd = 0;
    if (!absl::SimpleAtoi(entry->d_name, &fd)) continue;
    ++state.open_descriptors;
    const unsigned long inode = fd == dirfd(dir) ? 0 : SocketInode(fd);
    sockaddr_storage local{};
    socklen_t size = sizeof local;
    if (inode == 0 || getsockname(fd, reinterpret_cast<sockaddr*>(&local), &size) != 0 ||
        PortOf(local, nullptr) != port) {
      continue;
    }
    int listening = 0;
    size = sizeof listening;
    if (getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &size) != 0) continue;
    if (listening != 0) {
      // For a listening socket, TCP_INFO's unacked is the accept queue's length.
      tcp_info info{};
      size = sizeof info;
      if (getsockopt(fd, IPPROTO_TCP, TCP_INFO, &info, &size) != 0) continue;
      ++state.listeners;
      state.waiting += static_cast<int>(info.tcpi_unacked);
      continue;
    }
    AcceptedConnection connection{.fd = fd, .inode = inode, .address = {}};
    sockaddr_storage peer{};
    size = sizeof peer;
    if (getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &size) != 0 ||
        PortOf(peer, &connection.address) < 0) {
      continue;
    }
    state.accepted.push_back(std::move(connection));
  }
  closedir(dir);
  std::sort(state.accepted.begin(), state.accepted.end(),
            [](const AcceptedConnection& a, const AcceptedConnection& b) { return a.fd < b.fd; });
  return state;
}

void PrepareServingProcess() {
  static std::once_flag once;
  std::call_once(once, [] {
    rlimit limit{};
    if (getrlimit(RLIMIT_NOFILE, &limit) == 0 && limit.rlim_cur < limit.rlim_max) {
      limit.rlim_cur = limit.rlim_max;
      setrlimit(RLIMIT_NOFILE, &limit);
    }
    if (std::getenv("MALLOC_ARENA_MAX") == nullptr) mallopt(M_ARENA_MAX, kMallocArenas);
  });
}

absl::StatusOr<std::unique_ptr<RpcServer>> RpcServer::Start(RpcServerOptions options) {
  PrepareServingProcess();
  std::unique_ptr<RpcServer> server(new RpcServer(std::move(options)));
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<grpc::Server> built,
                       server->Build(server->options_.listen, &server->port_));
  {
    absl::MutexLock lock(&server->mutex_);
    server->server_ = std::move(built);
  }
  server->watcher_ = std::thread([raw = server.get()] { raw->Watch(); });
  return server;
}

absl::StatusOr<std::unique_ptr<grpc::Server>> RpcServer::Build(const std::string& listen,
                                                               int* port) const {
  grpc::ServerBuilder builder;
  ConfigureServer(builder, options_.max_request_bytes);
  for (grpc::Service* service : options_.services) builder.RegisterService(service);
  return StartServer(builder, listen, port);
}

void RpcServer::Watch() {
  int stalled = 0;
  absl::MutexLock lock(&mutex_);
  while (!mutex_.AwaitWithTimeout(absl::Condition(&stopping_), options_.check_interval)) {
    mutex_.Unlock();
    const ListenerState state = ListenersOn(port_);
    CutConnections(state);
    const bool deaf =
        state.waiting > 0 && state.open_descriptors + kDescriptorReserve <= state.descriptor_limit;
    stalled = deaf ? stalled + 1 : 0;
    if (stalled >= options_.stalled_checks) {
      stalled = 0;
      Rebuild(state.waiting);
    }
    mutex_.Lock();
  }
}

void RpcServer::Rebuild(int waiting) {
  const std::string listen =
      absl::StrCat(options_.listen.substr(0, options_.listen.rfind(':')), ":", port_);
  int port = 0;
  absl::StatusOr<std::unique_ptr<grpc::Server>> fresh = Build(listen, &port);
  if (!fresh.ok()) {
    LOG(WARNING) << "the server on " << listen << " accepts no connections (" << waiting
                 << " waiting) and could not be built again: " << fresh.status();
    return;
  }
  std::unique_ptr<grpc::Server> old;
  {
    absl::MutexLock lock(&mutex_);
    old = std::move(server_);
    server_ = *std::move(fresh);
    ++rebuilds_;
  }
  LOG(WARNING) << "the server on " << listen << " accepted no connections for "
               << options_.stalled_checks << " checks (" << waiting
               << " waiting; an accept error such as too many open files stops gRPC's "
                  "listener): built again on the same port";
  old->Shutdown(absl::ToChronoTime(absl::Now() + kRebuildGrace));
}

void RpcServer::CutConnections(const ListenerState& state) {
  ++checks_;
  std::map<unsigned long, uint64_t> seen;
  for (const AcceptedConnection& connection : state.accepted) {
    const auto it = first_seen_.find(connection.inode);
    seen[connection.inode] = it != first_seen_.end() ? it->second : checks_;
  }
  first_seen_ = std::move(seen);
  // Oldest first: each connection past a cap is one of the newest.
  std::vector<const AcceptedConnection*> oldest_first;
  for (const AcceptedConnection& connection : state.accepted) oldest_first.push_back(&connection);
  std::stable_sort(oldest_first.begin(), oldest_first.end(),
                   [&](const AcceptedConnection* a, const AcceptedConnection* b) {
                     return first_seen_[a->inode] < first_seen_[b->inode];
                   });
  std::map<std::string, int> per_address;
  int kept = 0, cut = 0;
  std::map<std::string, int> cut_from;
  for (const AcceptedConnection* next : oldest_first) {
    const AcceptedConnection& connection = *next;
    int& from_address = per_address[connection.address];
    if (from_address < options_.max_connections_per_address && kept < options_.max_connections) {
      ++from_address;
      ++kept;
      continue;
    }
    // Still the socket that was read (gRPC may have closed it, and the
    // descriptor gone to another since): shut down, which gRPC then sees as
    // the connection closed, and closes its descriptor itself.
    if (SocketInode(connection.fd) == connection.inode && shutdown(connection.fd, SHUT_RDWR) == 0) {
      ++cut;
      ++cut_from[connection.address];
    }
  }
  if (cut == 0) return;
  std::string from;
  for (const auto& [address, count] : cut_from) {
    absl::StrAppend(&from, from.empty() ? "" : ", ", count, " from ", address);
  }
  LOG(WARNING) << "the server on port " << port_ << " shut down " << cut
               << " connections past its caps (" << options_.max_connections_per_address
               << " per address, " << options_.max_connections << " in all): " << from;
}

void RpcServer::Shutdown(absl::Duration grace) {
  {
    absl::MutexLock lock(&mutex_);
    if (stopping_) return;
    stopping_ = true;
  }
  if (watcher_.joinable()) watcher_.join();
  std::unique_ptr<grpc::Server> server;
  {
    absl::MutexLock lock(&mutex_);
    server = std::move(server_);
  }
  if (server != nullptr) server->Shutdown(absl::ToChronoTime(absl::Now() + grace));
}

int RpcServer::rebuilds() const {
  absl::MutexLock lock(&mutex_);
  return rebuilds_;
}

RpcServer::~RpcServer() { Shutdown(absl::ZeroDuration()); }

}  // namespace ibr
