#include "tests/support/directory_stores.h"

#include <arpa/inet.h>
#include <glog/logging.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <thread>
#include <utility>

#include "absl/strings/str_split.h"

namespace ibr::testing {
namespace {

// Whether a Unix socket at `path` accepts a connection.
bool Accepts(const std::filesystem::path& path) {
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  const std::string name = path.string();
  CHECK_LT(name.size(), sizeof(address.sun_path)) << name;
  name.copy(address.sun_path, name.size());
  const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  PCHECK(fd >= 0) << "socket";
  const bool accepted =
      connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) == 0;
  close(fd);
  return accepted;
}

// A TCP port of 127.0.0.1 that nothing listens on now (the kernel's pick).
int FreeLoopbackPort() {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  PCHECK(fd >= 0) << "socket";
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t size = sizeof address;
  PCHECK(bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0 &&
         getsockname(fd, reinterpret_cast<sockaddr*>(&address), &size) == 0);
  close(fd);
  return ntohs(address.sin_port);
}

}  // namespace

std::string RedisServer::Binary() {
  const char* path = std::getenv("PATH");
  for (absl::string_view dir : absl::StrSplit(path ? path : "", ':', absl::SkipEmpty())) {
    const std::filesystem::path candidate =
        std::filesystem::path(std::string(dir)) / "redis-server";
    if (access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return "";
}

RedisServer::RedisServer(std::string password, std::optional<Tls> tls)
    : socket_(dir_ / "redis.sock"), password_(std::move(password)), tls_(std::move(tls)) {
  if (tls_.has_value()) tls_port_ = FreeLoopbackPort();
  Start();
}

RedisServer::~RedisServer() { Stop(); }

void RedisServer::Start() {
  const std::string binary = Binary();
  CHECK(!binary.empty()) << "redis-server is not installed";
  std::vector<std::string> argv = {
      binary, "--port",       "0",  "--unixsocket", socket_.string(),    "--save",
      "",     "--appendonly", "no", "--dir",        dir_.path().string()};
  if (!password_.empty()) argv.insert(argv.end(), {"--requirepass", password_});
  if (tls_.has_value()) {
    argv.insert(argv.end(), {"--bind", "127.0.0.1", "--tls-port", std::to_string(tls_port_),
                             "--tls-cert-file", tls_->cert.string(), "--tls-key-file",
                             tls_->key.string(), "--tls-ca-cert-file", tls_->ca.string()});
  }
  process_ = std::make_unique<ChildProcess>(argv, dir_ / "redis.log");
  // The socket's file appears at bind(), before redis-server listens on it:
  // until then a connection is refused. Ready is when one is accepted.
  bool ready = false;
  for (int k = 0; k < 1000 && !(ready = Accepts(socket_)); ++k) {
    CHECK(process_->running()) << "redis-server stopped: " << process_->log();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  CHECK(ready) << "redis-server did not start: " << process_->log();
}

void RedisServer::Stop() {
  if (process_ == nullptr) return;
  process_->Signal(SIGKILL);
  process_->Wait(10);
  process_.reset();
  std::filesystem::remove(socket_);
}

std::string StoreName(const ::testing::TestParamInfo<Store>& info) {
  return info.param == Store::kMemory ? "Memory" : "Redis";
}

DirectoryStore::DirectoryStore(Store store) : store_(store) {
  if (store_ != Store::kRedis) return;
  if (RedisServer::Binary().empty()) {
    unavailable_ = "redis-server is not installed (apt-get install redis-server)";
    return;
  }
  redis_ = std::make_unique<RedisServer>();
}

Directory* DirectoryStore::Open(const DirectorySettings& settings, Directory::Clock clock) {
  if (store_ == Store::kMemory && !directories_.empty()) return directories_.front().get();
  absl::StatusOr<std::unique_ptr<Directory>> directory = OpenDirectory(
      store_ == Store::kMemory ? "memory" : redis_->store(), settings, std::move(clock));
  CHECK(directory.ok()) << directory.status();
  directories_.push_back(std::move(*directory));
  return directories_.back().get();
}

DirectoryStoreTest::DirectoryStoreTest(DirectorySettings settings)
    : settings_(std::move(settings)), store_(GetParam()) {}

void DirectoryStoreTest::SetUp() {
  if (!store_.unavailable().empty()) GTEST_SKIP() << store_.unavailable();
  directory_ = OpenAnother();
}

Directory* DirectoryStoreTest::OpenAnother() {
  return store_.Open(settings_, [this] { return now_; });
}

void DirectoryStoreTest::RaceTwoTrackers(
    const std::function<void(int side, Directory* tracker)>& work) {
  Directory* other = OpenAnother();
  std::thread first(work, 0, directory_);
  std::thread second(work, 1, other);
  first.join();
  second.join();
}

}  // namespace ibr::testing
