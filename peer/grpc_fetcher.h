#ifndef IBR_PEER_GRPC_FETCHER_H_
#define IBR_PEER_GRPC_FETCHER_H_

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "buffer/buffer_service.h"
#include "ibr/v1/peer.grpc.pb.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "peer/internal/source_choice.h"
#include "peer/tracker_set.h"
#include "scene/scene.h"

namespace ibr {

// What a fetch delivers: the image's bytes, and its depth map's where the
// manifest lists one and some holder had it intact (else null: the image is
// usable without it, with depth searched per frame).
struct FetchedImage {
  std::shared_ptr<const std::string> image;
  std::shared_ptr<const std::string> depth;
};

struct GrpcFetcherOptions {
  std::string tracker;  // host:port, or several comma-separated (TrackerSet: failover)
  SceneManifest manifest;
  std::string self_peer_id;  // never fetch from this peer (a viewer's own entry)
  int max_in_flight = 4;     // parallel streams
  int max_attempts = 8;      // per image, over all sources
  // Streams started per image (or depth map) in any one second, at most: a
  // swarm of failing holders cannot burn max_attempts in milliseconds.
  int max_attempts_per_second = 4;
  // Per-attempt deadline: 4x the time the image should take at the measured
  // rate plus the source's round trip, clamped to [floor, cap].
  absl::Duration timeout_floor = absl::Milliseconds(750);
  absl::Duration timeout_cap = absl::Seconds(15);
  absl::Duration locate_ttl = absl::Milliseconds(500);  // holder lists cached this long
  // A source that failed rests this long (doubling with each failure in a
  // row, up to failure_cooldown_cap): it is picked only when no other holder
  // is left, and then not before its rest is over. Until its next success it
  // ranks behind the holders that did not fail.
  absl::Duration failure_cooldown = absl::Milliseconds(500);
  absl::Duration failure_cooldown_cap = absl::Seconds(8);
  // A holder whose channel is not up this long after the fetcher first
  // wanted it (a port that accepts and never answers, or refuses) has failed.
  // While a connected holder is left, no stream waits on a connect.
  absl::Duration connect_timeout = absl::Seconds(1);
  // Cost factor of an origin against a peer: the origin is the source of last resort.
  double origin_cost = 4.0;
  // Turns verified bytes into what the buffer holds (decoded image, ...).
  // Default: the FetchedImage itself.
  std::function<ImagePayload(ImageId, FetchedImage)> make_payload;
};

struct SourceStats {
  std::string peer_id;
  std::string address;
  bool origin = false;
  uint64_t bytes = 0;   // received from it, verified or not
  int streams = 0;      // Fetch calls made to it
  int failures = 0;     // calls or connects that ended in error or timeout
  int corrupt = 0;      // images from it that failed SHA-256
  bool banned = false;  // sent bad bytes: no longer used
  double rtt_ms = 0;    // smoothed
};

struct FetcherStats {
  int images = 0;         // fetches started
  int arrived = 0;        // verified images
  int depth_arrived = 0;  // verified depth maps, fetched after their image
  int depth_missed = 0;   // listed depth maps no holder had intact: their image came alone
  int failed = 0;         // given up after max_attempts or with no source
  int cancels = 0;
  int requests = 0;  // Fetch streams opened
  int retries = 0;   // streams beyond the first of an image
  uint64_t bytes = 0;
  std::vector<SourceStats> sources;  // by address
};

// The buffer manager's network side: moves images, and after each its depth
// map where the manifest lists one, from the origin and the live holders the
// tracker knows, over gRPC server streams.
// - picks a source per attempt by expected time: round trip plus the image at
//   the source's measured rate, scaled by its load (its announced streams and
//   ours to it); an origin costs origin_cost times more;
// - at most max_in_flight streams at once (worker threads, sync API);
// - SHA-256 against the manifest before an image counts; a source that sent
//   bad bytes is banned (used again only when nothing else holds the image);
// - a source whose call or connect failed rests (failure_cooldown, doubling)
//   and ranks behind the others until it succeeds again; holders that are
//   connected go before those still connecting, so that fake holders (a port
//   that never answers) cost a fetch next to nothing while an honest one is
//   up; at most max_attempts_per_second streams per file;
// - Cancel() withdraws a queued fetch or TryCancel()s the stream;
// - on error or deadline, retries elsewhere and resumes from the bytes
//   already received (identical bytes everywhere: the hash decides at the end).
class GrpcFetcher : public Fetcher {
 public:
  static absl::StatusOr<std::unique_ptr<GrpcFetcher>> Create(GrpcFetcherOptions options);
  ~GrpcFetcher() override;  // cancels everything and joins the workers

  // Fetcher: `image` indexes options.manifest.images.
  void Start(RefIndex image, std::shared_ptr<FetchSink> sink) override;
  void Cancel(RefIndex image) override;

  // Fetches the images (indices into the manifest) and blocks until each has
  // arrived or failed; results in the same order.
  std::vector<absl::StatusOr<FetchedImage>> FetchAll(const std::vector<int>& images);

  FetcherStats stats() const;

 private:
  struct Job {
    RefIndex image;
    std::function<void(uint64_t, uint64_t)> progress;  // over the image and its depth map
    std::function<void(absl::StatusOr<FetchedImage>)> done;
    bool cancelled = false;                  // guarded by mutex_
    grpc::ClientContext* context = nullptr;  // the live stream, guarded by mutex_
  };
  struct Source {
    SourceStats stats;
    std::shared_ptr<grpc::Channel> channel;
    std::unique_ptr<v1::Peer::Stub> stub;
    bool pinged = false;
    int in_flight = 0;
    uint32_t load = 0;
    internal::SourceHealth health;
    // Since when the fetcher has waited for its channel to come up; never
    // while it is up.
    absl::Time connect_since = absl::InfinitePast();
  };
  struct Candidate {
    std::string key;  // its source's in sources_: "PEER_ID@HOST:PORT"
    std::string peer_id;
    bool origin = false;
    uint32_t load = 0;
  };
  // One image's transfer over its attempts: the bytes so far, in order from
  // offset 0 (the next stream resumes at their end), and who sent them.
  struct Partial {
    std::shared_ptr<std::string> bytes = std::make_shared<std::string>();
    std::set<std::string> contributors;      // sources of `bytes`
    std::set<std::string> tried;             // sources streamed from
    std::vector<absl::Time> attempt_starts;  // of the streams, oldest first
    std::string last_error = "no live holder";
    void Discard() {
      bytes->clear();
      contributors.clear();
    }
  };
  // How one Fetch stream went.
  struct StreamResult {
    std::string address;
    uint64_t offset = 0;    // where it started
    uint64_t received = 0;  // bytes it appended
    grpc::Status status;
    bool misfit = false;  // a chunk did not fit the image (the stream was cancelled)
    absl::Time start;
    absl::Time first_chunk = absl::InfiniteFuture();  // never, without a chunk
    absl::Time end;
  };
  enum class Outcome { kArrived, kRetry, kCancelled };
  // One file of an image: the image, or its depth map.
  struct AssetSpec {
    v1::Asset asset = v1::ASSET_IMAGE;
    ImageId id;
    uint64_t byte_size = 0;
    std::string sha256;
    std::string label;            // "image 4 ('r003.png')", "depth map of image 4 ('r003.png')"
    uint64_t progress_base = 0;   // bytes of the job before this file
    uint64_t progress_total = 0;  // bytes of the whole job
  };

  GrpcFetcher(GrpcFetcherOptions options, std::unique_ptr<TrackerSet> trackers);
  void Enqueue(std::shared_ptr<Job> job);
  void Work();
  // Fetches a job's image, then its depth map, and reports to the job.
  void Transfer(Job& job);
  // Runs attempts at one file until one delivers it (its bytes), the job is
  // cancelled (CANCELLED), or max_attempts are spent (UNAVAILABLE).
  absl::StatusOr<std::shared_ptr<const std::string>> TransferAsset(Job& job,
                                                                   const AssetSpec& asset);
  // One attempt: choose a source, stream from the end of `partial`, settle.
  Outcome Attempt(Job& job, const AssetSpec& asset, int attempt, Partial& partial);
  // Counts the cancel when the job is cancelled.
  bool CancelledNow(Job& job);
  // The best source for an image (internal::ChooseSource); empty when no live
  // holder is known. While the best is a holder still connecting, it waits
  // (up to connect_timeout) for one to come up or fail. When the best is
  // resting, it waits for the end of that rest. Returns early when the job
  // is cancelled.
  std::string PickSource(Job& job, ImageId id, uint64_t bytes_left,
                         const std::set<std::string>& tried);
  // Whether the source's channel is up; asks it to connect, and counts a
  // refused connect, or one past connect_timeout, as a failure. mutex_ held.
  bool CheckConnected(Source& source, absl::Time now);
  // A failed call or connect: the source rests. Returns the rest. mutex_ held.
  absl::Duration FailSource(Source& source, absl::Time now);
  // Waits until `until` unless the job is cancelled or the fetcher stops
  // meanwhile; false then. With `lock` held on mutex_.
  bool SleepUntil(std::unique_lock<std::mutex>& lock, Job& job, absl::Time until);
  // No holder known: waits a little (peers may be announcing) and looks again.
  void AwaitHolders(ImageId id, int attempt);
  std::vector<Candidate> Holders(ImageId id, bool refresh);
  void PingIfNew(const std::string& address);
  absl::Duration Deadline(const std::string& address, uint64_t bytes_left);
  // Makes `context` the job's live stream and counts it; the stub to call, or
  // nullptr (and the cancel counted) when the job was cancelled meanwhile.
  v1::Peer::Stub* BeginStream(Job& job, const std::string& address, bool retry,
                              grpc::ClientContext* context);
  // Reads the stream's chunks onto `partial`, stopping at one that does not fit.
  StreamResult ReceiveChunks(v1::Peer::Stub& stub, const std::string& address,
                             grpc::ClientContext* context, Job& job, const AssetSpec& asset,
                             Partial& partial);
  // Records the stream in the stats, verifies a complete image, and says what
  // comes next.
  Outcome Settle(Job& job, const AssetSpec& asset, const StreamResult& stream, Partial& partial);
  // The outcomes, recorded in the source's stats; mutex_ held.
  void EndStream(Job& job, const StreamResult& stream, Partial& partial);
  void RecordMisfit(const AssetSpec& asset, const StreamResult& stream, Partial& partial);
  void RecordFailure(const AssetSpec& asset, const StreamResult& stream, Partial& partial);
  void RecordCorrupt(const AssetSpec& asset, Partial& partial);
  void RecordArrival(const AssetSpec& asset, const StreamResult& stream);
  // No attempt delivered the file: counts the failure; the error.
  absl::Status GiveUp(const AssetSpec& asset, const Partial& partial);

  const GrpcFetcherOptions options_;
  const std::string scene_id_;
  const std::unique_ptr<TrackerSet> trackers_;

  mutable std::mutex mutex_;        // guards everything below
  std::condition_variable wake_;    // a job was queued, or the fetcher stops
  std::condition_variable rested_;  // a job was cancelled, or the fetcher stops
  bool stopping_ = false;
  std::deque<std::shared_ptr<Job>> queue_;
  std::map<RefIndex, std::shared_ptr<Job>> jobs_;  // queued or active, by image
  std::map<std::string, Source> sources_;          // by peer id @ address
  std::map<ImageId, std::vector<Candidate>> holders_;
  absl::Time holders_time_ = absl::InfinitePast();
  double bytes_per_second_ = 50e6;  // smoothed over completed streams; a guess at first
  FetcherStats stats_;
  std::vector<std::thread> workers_;
};

}  // namespace ibr

#endif  // IBR_PEER_GRPC_FETCHER_H_
