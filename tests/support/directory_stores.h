#ifndef IBR_TESTS_SUPPORT_DIRECTORY_STORES_H_
#define IBR_TESTS_SUPPORT_DIRECTORY_STORES_H_

#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/process.h"
#include "tests/support/test_support.h"
#include "tracker/directory.h"

namespace ibr::testing {

// A redis-server of its own for a test: on a unix socket in a temp dir, no
// TCP port, no persistence; killed when this object goes.
class RedisServer {
 public:
  // Where redis-server is on PATH; "" if it is not installed.
  static std::string Binary();

  // Redis over TLS too, on a TCP port of loopback: its certificate and key,
  // and the CA whose certificates it takes from clients (tls-auth-clients).
  struct Tls {
    std::filesystem::path cert, key, ca;
  };

  // CHECKs that it starts (within 10 s). With a `password`, Redis asks every
  // connection for it (requirepass); with `tls`, it also serves TLS
  // (tls_port).
  explicit RedisServer(std::string password = "", std::optional<Tls> tls = std::nullopt);
  ~RedisServer();
  RedisServer(const RedisServer&) = delete;
  RedisServer& operator=(const RedisServer&) = delete;

  std::string store() const { return "unix://" + socket_.string(); }  // for OpenDirectory
  int tls_port() const { return tls_port_; }                          // 0 without TLS
  void Stop();
  void Start();  // again, on the same socket, empty

 private:
  TempDir dir_;
  std::filesystem::path socket_;
  std::string password_;
  std::optional<Tls> tls_;
  int tls_port_ = 0;
  std::unique_ptr<ChildProcess> process_;
};

// The stores the Directory tests run against, as a test parameter:
//   INSTANTIATE_TEST_SUITE_P(Stores, MyTest, AllStores(), StoreName);
enum class Store { kMemory, kRedis };
inline auto AllStores() { return ::testing::Values(Store::kMemory, Store::kRedis); }
std::string StoreName(const ::testing::TestParamInfo<Store>& info);

// A test fixture's directories on one store: for kRedis a redis-server of its
// own (the test is skipped, with a message, where redis-server is not
// installed). Open() again gives a second tracker on the same Redis; for
// kMemory there is one directory, and Open() returns it again.
class DirectoryStore {
 public:
  explicit DirectoryStore(Store store);
  // Why the store cannot run here ("" when it can): GTEST_SKIP with it.
  const std::string& unavailable() const { return unavailable_; }
  Directory* Open(const DirectorySettings& settings, Directory::Clock clock);
  RedisServer* redis() { return redis_.get(); }

 private:
  Store store_;
  std::string unavailable_;
  std::unique_ptr<RedisServer> redis_;
  std::vector<std::unique_ptr<Directory>> directories_;
};

// A test of the Directory on each store (TEST_P, instantiated with
// AllStores()): directory_ is opened with the settings given, on a fake clock
// that reads now_; the test is skipped where the store cannot run.
class DirectoryStoreTest : public ::testing::TestWithParam<Store> {
 protected:
  explicit DirectoryStoreTest(DirectorySettings settings);
  void SetUp() override;

  // Another tracker on the same store, with the same settings and clock (for
  // kMemory the same directory: one process, one world).
  Directory* OpenAnother();
  // Runs work(0, directory_) and work(1, OpenAnother()) on two threads at
  // once, as two trackers serving one store do; returns when both are done.
  void RaceTwoTrackers(const std::function<void(int side, Directory* tracker)>& work);

  absl::Time now_ = absl::FromUnixSeconds(1000);
  Directory* directory_ = nullptr;

 private:
  DirectorySettings settings_;
  DirectoryStore store_;
};

}  // namespace ibr::testing

#endif  // IBR_TESTS_SUPPORT_DIRECTORY_STORES_H_
