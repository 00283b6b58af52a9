#include "bench/transport_clients.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <latch>
#include <limits>
#include <mutex>
#include <thread>
#include <utility>

#include <glog/logging.h>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/stats.h"
#include "common/status.h"
#include "proto/rpc.h"

namespace ibr {
namespace {

using Clock = std::chrono::steady_clock;

// `clients` workers (their connections already open) pull image indices from
// one counter until `fetches` images have arrived; the clock starts when all
// are released at once.
absl::StatusOr<Measurement> MeasureOnce(std::vector<std::unique_ptr<Client>>& clients, int fetches,
                                        int images) {
  std::atomic<int> next{0};
  std::atomic<uint64_t> bytes{0};
  std::atomic<int64_t> first_ns{std::numeric_limits<int64_t>::max()};
  std::latch start(1);
  std::mutex error_mutex;
  absl::Status error;
  std::vector<std::thread> workers;
  Clock::time_point t0;
  for (auto& client : clients) {
    workers.emplace_back([&, c = client.get()] {
      start.wait();
      for (int i; (i = next++) < fetches;) {
        absl::StatusOr<uint64_t> got = c->Fetch(i % images);
        if (!got.ok()) {
          std::lock_guard lock(error_mutex);
          error = got.status();
          return;
        }
        bytes += *got;
        const int64_t ns =
            std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
        int64_t seen = first_ns.load();
        while (ns < seen && !first_ns.compare_exchange_weak(seen, ns)) {
        }
      }
    });
  }
  t0 = Clock::now();
  start.count_down();
  for (std::thread& worker : workers) worker.join();
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  IBR_RETURN_IF_ERROR(error);
  return Measurement{bytes / 1e6 / seconds, first_ns.load() / 1e6};
}

}  // namespace

LoopbackSocket::LoopbackSocket(bool listening) : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  // A loopback socket on a port of the kernel's choice: a failure is the machine's.
  PCHECK(bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0)
      << "bind to 127.0.0.1";
  if (listening) listen(fd_, 1024);
  socklen_t length = sizeof(address);
  getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length);
  port_ = ntohs(address.sin_port);
}

LoopbackSocket::~LoopbackSocket() { close(fd_); }

std::string LoopbackSocket::address() const { return absl::StrCat("127.0.0.1:", port_); }

int FreePort() { return LoopbackSocket(/*listening=*/false).port(); }

int Connect(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(port);
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    close(fd);
    return -1;
  }
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  return fd;
}

GrpcClient::GrpcClient(const std::string& address, std::string scene_id,
                       const std::vector<BenchImage>& images)
    : channel_(MakeChannel(address)),
      stub_(v1::Peer::NewStub(channel_)),
      scene_id_(std::move(scene_id)),
      images_(images) {}

bool GrpcClient::Connected() {
  return channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(5));
}

absl::StatusOr<uint64_t> GrpcClient::Fetch(int image) {
  const BenchImage& target = images_[image];
  v1::FetchRequest request;
  request.set_scene_id(scene_id_);
  request.set_image_id(target.id);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  auto reader = stub_->Fetch(&context, request);
  buffer_.clear();
  buffer_.reserve(target.size);
  v1::FetchChunk chunk;
  while (reader->Read(&chunk)) {
    if (buffer_.empty()) {
      buffer_.swap(*chunk.mutable_data());  // the first chunk: no copy
    } else {
      buffer_.append(chunk.data());
    }
  }
  IBR_RETURN_IF_ERROR(Annotate(FromGrpc(reader->Finish()), "Fetch " + target.name));
  if (buffer_.size() != target.size) return absl::DataLossError("short image " + target.name);
  return buffer_.size();
}

HttpClient::HttpClient(int port, const std::vector<BenchImage>& images)
    : fd_(Connect(port)), images_(images) {}

HttpClient::~HttpClient() {
  if (fd_ >= 0) close(fd_);
}

absl::StatusOr<uint64_t> HttpClient::Fetch(int image) {
  const BenchImage& target = images_[image];
  const std::string request =
      absl::StrCat("GET /", target.name, " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  if (send(fd_, request.data(), request.size(), MSG_NOSIGNAL) !=
      static_cast<ssize_t>(request.size())) {
    return absl::UnavailableError("nginx: send failed");
  }
  // Headers (and maybe the start of the body) arrive in `pending_`.
  size_t header_end;
  while ((header_end = pending_.find("\r\n\r\n")) == std::string::npos) {
    IBR_RETURN_IF_ERROR(ReadMore());
  }
  const std::string headers = pending_.substr(0, header_end);
  if (!absl::StartsWith(headers, "HTTP/1.1 200")) {
    return absl::NotFoundError(
        absl::StrCat("nginx: ", headers.substr(0, headers.find('\r')), " for ", target.name));
  }
  uint64_t length = 0;
  for (absl::string_view line : absl::StrSplit(headers, "\r\n")) {
    if (absl::StartsWithIgnoreCase(line, "content-length:")) {
      (void)absl::SimpleAtoi(absl::StripAsciiWhitespace(line.substr(15)), &length);
    }
  }
  buffer_.clear();
  buffer_.reserve(length);
  buffer_.append(pending_, header_end + 4, std::string::npos);
  pending_.clear();
  char chunk[256 << 10];
  while (buffer_.size() < length) {
    const ssize_t n = recv(fd_, chunk, std::min<size_t>(sizeof(chunk), length - buffer_.size()), 0);
    if (n <= 0) return absl::UnavailableError("nginx: connection closed mid-body");
    buffer_.append(chunk, n);
  }
  if (length != target.size) return absl::DataLossError("nginx: wrong size for " + target.name);
  return length;
}

absl::Status HttpClient::ReadMore() {
  char chunk[16 << 10];
  const ssize_t n = recv(fd_, chunk, sizeof(chunk), 0);
  if (n <= 0) return absl::UnavailableError("nginx: connection closed");
  pending_.append(chunk, n);
  return absl::OkStatus();
}

absl::StatusOr<Measurement> Measure(int parallel, const Workload& workload,
                                    const ClientFactory& make_client) {
  std::vector<std::unique_ptr<Client>> clients;
  for (int i = 0; i < parallel; ++i) {
    IBR_ASSIGN_OR_RETURN(std::unique_ptr<Client> client, make_client());
    clients.push_back(std::move(client));
  }
  IBR_RETURN_IF_ERROR(MeasureOnce(clients, workload.images, workload.images).status());  // warm-up
  std::vector<double> rates, firsts;
  for (int run = 0; run < workload.runs; ++run) {
    IBR_ASSIGN_OR_RETURN(Measurement m, MeasureOnce(clients, workload.fetches, workload.images));
    rates.push_back(m.mb_per_s);
    firsts.push_back(m.first_image_ms);
  }
  return Measurement{Median(rates), Median(firsts)};
}

}  // namespace ibr
