#ifndef IBR_BENCH_TRANSPORT_CLIENTS_H_
#define IBR_BENCH_TRANSPORT_CLIENTS_H_

// The transport benchmark's clients and its clock: connections that fetch
// whole images into memory, from an `ibr peer` (gRPC Fetch) or from nginx
// (HTTP/1.1 keep-alive), doing the same client-side work (every byte into a
// buffer of the image's size, no hashing), and the throughput of many of them
// fetching in parallel.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ibr/v1/peer.grpc.pb.h"

namespace ibr {

// A TCP socket bound to a free loopback port, closed when it goes: listening
// (the kernel accepts connections into its backlog, no byte is ever answered)
// or not (connects are refused while it holds the port).
class LoopbackSocket {
 public:
  explicit LoopbackSocket(bool listening);
  ~LoopbackSocket();
  LoopbackSocket(const LoopbackSocket&) = delete;
  LoopbackSocket& operator=(const LoopbackSocket&) = delete;

  int port() const { return port_; }
  std::string address() const;  // 127.0.0.1:PORT

 private:
  int fd_;
  int port_ = 0;
};

// A loopback port that was free a moment ago.
int FreePort();

// A TCP connection to 127.0.0.1:`port` with TCP_NODELAY; -1 if refused.
int Connect(int port);

// An image the clients fetch: its id (gRPC), name (HTTP) and size, bytes.
struct BenchImage {
  uint32_t id;
  std::string name;
  uint64_t size;
};

// One connection that fetches whole images (by index into its images) into
// memory; the bytes it received.
class Client {
 public:
  virtual ~Client() = default;
  virtual absl::StatusOr<uint64_t> Fetch(int image) = 0;
};

// ibr.v1.Peer/Fetch of scene `scene_id` on one channel.
class GrpcClient : public Client {
 public:
  GrpcClient(const std::string& address, std::string scene_id,
             const std::vector<BenchImage>& images);
  bool Connected();  // waits up to 5 s
  absl::StatusOr<uint64_t> Fetch(int image) override;

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Peer::Stub> stub_;
  std::string scene_id_;
  const std::vector<BenchImage>& images_;
  std::string buffer_;
};

// HTTP/1.1 with keep-alive: GET, headers, Content-Length bytes of body.
class HttpClient : public Client {
 public:
  HttpClient(int port, const std::vector<BenchImage>& images);
  ~HttpClient() override;
  bool Connected() const { return fd_ >= 0; }
  absl::StatusOr<uint64_t> Fetch(int image) override;

 private:
  absl::Status ReadMore();

  int fd_;
  const std::vector<BenchImage>& images_;
  std::string pending_;
  std::string buffer_;
};

struct Measurement {
  double mb_per_s = 0;
  double first_image_ms = 0;  // from the release of all clients to the first image complete
};

// Opens a client's connection; called once per parallel fetch, before the clock starts.
using ClientFactory = std::function<absl::StatusOr<std::unique_ptr<Client>>()>;

// How much one configuration fetches.
struct Workload {
  int images = 0;   // in the scene: fetches cycle over them
  int fetches = 0;  // images per timed run
  int runs = 0;     // timed runs after a warm-up; the result is their median
};

// `parallel` clients, each with its connection open, fetch the scene once to
// warm up, then `workload.runs` times `workload.fetches` images: the medians.
absl::StatusOr<Measurement> Measure(int parallel, const Workload& workload,
                                    const ClientFactory& make_client);

}  // namespace ibr

#endif  // IBR_BENCH_TRANSPORT_CLIENTS_H_
