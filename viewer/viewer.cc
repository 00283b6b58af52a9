#include "viewer/viewer.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <optional>
#include <thread>
#include <utility>

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "buffer/buffer_service.h"
#include "common/stats.h"
#include "common/status.h"
#include "peer/announcer.h"
#include "peer/grpc_fetcher.h"
#include "peer/image_store.h"
#include "peer/peer_service.h"
#include "peer/tracker_client.h"
#include "proto/rpc.h"
#include "proto/rpc_server.h"
#include "render/metrics.h"
#include "scene/io/depth_io.h"
#include "scene/io/image_io.h"
#include "scene/ranking.h"
#include "viewer/disk_fetcher.h"

namespace ibr {
namespace {

using Clock = std::chrono::steady_clock;
using FrameCallback = std::function<absl::Status(const ViewerFrame&)>;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out.push_back('\\');
    if (static_cast<unsigned char>(c) >= 0x20) out.push_back(c);
  }
  return out + "\"";
}

// What the buffer holds for an image: the verified bytes and the decoded image.
struct CachedImage {
  cv::Mat bgr;    // empty: the image did not decode
  cv::Mat depth;  // its depth map, decoded; empty: none
  cv::Mat confidence;
  cv::Mat provenance;
  // DeriveMeshDepth's, derived once here rather than every frame.
  cv::Mat mesh_depth, seen_mesh_depth, no_surface_distance;
  cv::Vec3b background_bgr;
};

// The viewer's Peer service: serves its cache under its own peer id.
PeerServiceOptions ServeAs(const std::string& peer_id) {
  PeerServiceOptions options;
  options.peer_id = peer_id;
  return options;
}

// The fetcher's part of a ViewerSummary.
void AddFetches(const FetcherStats& stats, ViewerSummary& summary) {
  summary.requests = stats.requests;
  summary.retries = stats.retries;
  summary.cancels = stats.cancels;
  summary.failed = stats.failed;
  for (const SourceStats& s : stats.sources) summary.bytes_per_source[s.peer_id] += s.bytes;
}

// A viewer joined to a scene, running the three parallel tasks of thesis
// §4.3.1: it serves what it has fetched (and announces it), fetches on the
// gRPC fetcher's workers, manages the buffer on the buffer service's thread
// and renders on the calling thread. Join starts them in that order; Stop,
// also run by the destructor, stops them in the reverse order.
class ViewerSession {
 public:
  static absl::StatusOr<std::unique_ptr<ViewerSession>> Join(const ViewerOptions& options);
  // A scene from disk, no swarm: the references read by a DiskFetcher.
  static absl::StatusOr<std::unique_ptr<ViewerSession>> Open(const ViewerOptions& options);
  ~ViewerSession() { Stop(); }

  // The start-up, then a frame for each pose of the path, paced; stops the
  // session and returns its summary.
  absl::StatusOr<ViewerSummary> Run(const FrameCallback& on_frame);

 private:
  ViewerSession(const ViewerOptions& options, Clock::time_point joined, std::string scene_id,
                SceneManifest manifest);
  absl::Status StartServing();
  absl::Status StartFetching();
  // What the buffer holds of a fetched image: it and its depth map decoded
  // (on the fetcher's workers), and both added to the served store.
  std::shared_ptr<const CachedImage> Cache(ImageId id, const FetchedImage& fetched);
  absl::Status StartBuffer();
  // As a player buffers before playing: waits, at most startup_wait_s, for
  // the first viewpoint's texture set to fill. Afterwards no frame waits.
  void WaitForFirstTexture(const Camera& target);
  // The virtual camera of a request: the scene camera's intrinsics scaled to
  // its width (or the options' width).
  Camera TargetOf(const ViewRequest& request) const;
  // The buffer's texture set for a viewpoint: the buffer manager's step for
  // it (promote what has arrived, require what is missing) is local work on
  // its thread, microseconds; nothing here waits on the network.
  std::shared_ptr<const TextureSet> TextureFor(const Camera& target);
  ViewerFrame RenderFrame(int index, const Camera& target, const TextureSet& texture);
  // Stops the buffer service, the fetcher, the announcer and the server, in
  // that order (each uses the ones after it); idempotent.
  void Stop();

  const ViewerOptions options_;
  const Clock::time_point joined_;
  const std::string scene_id_;
  const SceneManifest manifest_;
  const std::string peer_id_;
  const int texture_slots_;   // references per rendering
  const double focus_depth_;  // of its viewpoints: the scene's mid depth, scene units
  RenderOptions render_;      // options.render for these slots and the scene's depth range
  ImageStore store_;          // every image fetched, served to others
  PeerService peer_service_;
  std::unique_ptr<RpcServer> server_;
  std::unique_ptr<Announcer> announcer_;
  // Exactly one of the two fetchers: the swarm's or, for a local scene, the
  // disk's (which reads local_scene_); fetcher_ is it.
  std::optional<Scene> local_scene_;
  std::unique_ptr<GrpcFetcher> grpc_fetcher_;  // its workers use store_ and announcer_
  std::unique_ptr<DiskFetcher> disk_fetcher_;  // its workers use store_
  Fetcher* fetcher_ = nullptr;
  std::unique_ptr<BufferService> service_;  // its thread uses fetcher_
  FetcherStats FetchStats() const {
    return grpc_fetcher_ != nullptr ? grpc_fetcher_->stats() : disk_fetcher_->stats();
  }
};

absl::StatusOr<std::unique_ptr<ViewerSession>> ViewerSession::Join(const ViewerOptions& options) {
  const Clock::time_point joined = Clock::now();
  IBR_ASSIGN_OR_RETURN(auto scene,
                       GetSceneFromTracker(options.tracker, options.scene_id, options.scene_name));
  std::unique_ptr<ViewerSession> session(
      new ViewerSession(options, joined, std::move(scene.first), std::move(scene.second)));
  IBR_RETURN_IF_ERROR(session->StartServing());
  IBR_RETURN_IF_ERROR(session->StartFetching());
  IBR_RETURN_IF_ERROR(session->StartBuffer());
  return session;
}

absl::StatusOr<std::unique_ptr<ViewerSession>> ViewerSession::Open(const ViewerOptions& options) {
  const Clock::time_point joined = Clock::now();
  LoadSceneOptions load;
  load.verify_images = false;  // each image is checked when the buffer reads it
  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(options.scene_dir, load));
  for (const std::string& warning : scene.warnings) LOG(WARNING) << warning;
  std::string scene_id = SceneIdOf(scene.manifest);
  std::unique_ptr<ViewerSession> session(
      new ViewerSession(options, joined, std::move(scene_id), scene.manifest));
  session->local_scene_ = std::move(scene);
  IBR_RETURN_IF_ERROR(session->StartFetching());
  IBR_RETURN_IF_ERROR(session->StartBuffer());
  return session;
}

ViewerSession::ViewerSession(const ViewerOptions& options, Clock::time_point joined,
                             std::string scene_id, SceneManifest manifest)
    : options_(options),
      joined_(joined),
      scene_id_(std::move(scene_id)),
      manifest_(std::move(manifest)),
      // Under TLS the viewer is who its certificate says.
      peer_id_(!options.peer_id.empty() ? options.peer_id
               : ProcessTls() != nullptr && !ProcessTls()->name.empty()
                   ? ProcessTls()->name
                   : absl::StrCat("viewer-", getpid())),
      texture_slots_(std::clamp(options.render.refs, 1, static_cast<int>(manifest_.images.size()))),
      focus_depth_(std::sqrt(manifest_.depth_range.near * manifest_.depth_range.far)),
      render_(options.render),
      store_(manifest_),
      peer_service_(&store_, ServeAs(peer_id_)) {
  render_.refs = texture_slots_;
  render_.depth_range = manifest_.depth_range;
}

absl::Status ViewerSession::StartServing() {
  IBR_ASSIGN_OR_RETURN(server_, RpcServer::Start({.listen = options_.listen,
                                                  .max_request_bytes = kPeerMaxRequestBytes,
                                                  .services = {&peer_service_}}));
  const int port = server_->port();
  AnnouncerOptions announce;
  announce.tracker = options_.tracker;
  announce.manifest = manifest_;
  announce.peer_id = peer_id_;
  announce.address = options_.advertise.empty()
                         ? AdvertisedAddress(options_.listen, port, "127.0.0.1")
                         : absl::StrCat(options_.advertise, ":", port);
  announce.role = v1::ROLE_VIEWER;
  announce.held = [this] { return store_.Held(); };
  announce.load = [this] { return peer_service_.load(); };
  IBR_ASSIGN_OR_RETURN(announcer_, Announcer::Start(announce));
  return absl::OkStatus();
}

absl::Status ViewerSession::StartFetching() {
  // Decoded on the fetcher's workers, so the render thread gets images ready to use.
  auto make_payload = [this](ImageId id, const FetchedImage& fetched) {
    return ImagePayload(std::shared_ptr<const CachedImage>(Cache(id, fetched)));
  };
  if (local_scene_.has_value()) {
    disk_fetcher_ = std::make_unique<DiskFetcher>(*local_scene_, make_payload);
    fetcher_ = disk_fetcher_.get();
    return absl::OkStatus();
  }
  GrpcFetcherOptions fetch;
  fetch.tracker = options_.tracker;
  fetch.manifest = manifest_;
  fetch.self_peer_id = peer_id_;
  fetch.max_in_flight = options_.max_in_flight;
  fetch.make_payload = make_payload;
  IBR_ASSIGN_OR_RETURN(grpc_fetcher_, GrpcFetcher::Create(fetch));
  fetcher_ = grpc_fetcher_.get();
  return absl::OkStatus();
}

std::shared_ptr<const CachedImage> ViewerSession::Cache(ImageId id, const FetchedImage& fetched) {
  const ReferenceImage& image = *manifest_.FindImage(id);
  auto cached = std::make_shared<CachedImage>();
  // Added first: the store checks the bytes against the manifest entry and its
  // camera (size, SHA-256, header, structure: CheckImageBytes), so nothing is
  // decoded at a size its camera does not have, and the check is made once.
  const absl::Status added = store_.Add(id, fetched.image);
  if (!added.ok()) {
    LOG(WARNING) << "image " << image.name << " is not rendered from: " << added;
    return cached;
  }
  absl::StatusOr<cv::Mat> bgr = DecodeImage(*fetched.image, absl::StrCat("image ", image.name));
  if (bgr.ok()) {
    cached->bgr = *bgr;
  } else {
    // Verified bytes that do not decode: unusable for this reference, never fatal.
    LOG(WARNING) << "image " << image.name << " is not rendered from: " << bgr.status();
  }
  if (fetched.depth != nullptr) {
    const Camera camera = manifest_.CameraOf(image);
    absl::StatusOr<DepthMap> map =
        DecodeDepthMap(*fetched.depth, camera.width(), camera.height(), image.depth_range,
                       absl::StrCat("depth map of image ", image.name));
    if (map.ok()) {
      ReferenceView view(id, camera, cached->bgr, map->depth, map->confidence);
      view.provenance = map->provenance;
      DeriveMeshDepth(view);
      cached->depth = view.depth;
      cached->confidence = view.confidence;
      cached->provenance = view.provenance;
      cached->mesh_depth = view.mesh_depth;
      cached->seen_mesh_depth = view.seen_mesh_depth;
      cached->no_surface_distance = view.no_surface_distance;
      cached->background_bgr = view.background_bgr;
    } else {
      LOG(WARNING) << map.status().message()
                   << "; the image is used without it (its depth is searched per frame)";
    }
    const absl::Status depth_added = store_.AddDepth(id, fetched.depth);
    LOG_IF(WARNING, !depth_added.ok()) << depth_added;
  }
  if (announcer_ != nullptr) announcer_->Notify();
  return cached;
}

absl::Status ViewerSession::StartBuffer() {
  BufferServiceOptions buffer;
  buffer.buffer.texture_slots = texture_slots_;
  buffer.buffer.communication_slots = options_.communication_slots;
  buffer.buffer.prefetch = options_.prefetch;
  buffer.policy = options_.policy;
  // Ranked by what each reference sees of the view, so that turning in place
  // brings in the references looking where the camera now looks.
  for (const ReferenceImage& image : manifest_.images) {
    buffer.references.push_back(ReferencePoseOf(manifest_.CameraOf(image)));
  }
  buffer.weight = ViewCoverageWeight;
  IBR_ASSIGN_OR_RETURN(service_, BufferService::Create(buffer, fetcher_));
  return absl::OkStatus();
}

void ViewerSession::WaitForFirstTexture(const Camera& target) {
  service_->SetViewpoint(ViewOf(target, focus_depth_));
  const Clock::time_point until =
      Clock::now() + std::chrono::milliseconds(static_cast<int>(options_.startup_wait_s * 1000));
  while (Clock::now() < until &&
         static_cast<int>(service_->Texture()->images.size()) < texture_slots_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

Camera ViewerSession::TargetOf(const ViewRequest& request) const {
  return Camera(ScaledIntrinsics(manifest_.cameras.front().intrinsics,
                                 request.width > 0 ? request.width : options_.width),
                request.cam_from_world);
}

std::shared_ptr<const TextureSet> ViewerSession::TextureFor(const Camera& target) {
  service_->SetViewpoint(ViewOf(target, focus_depth_));
  service_->WaitIdle();
  // Published after this viewpoint's step, so its mean rank and ideal flag
  // are under this viewpoint's ranking.
  return service_->Texture();
}

ViewerFrame ViewerSession::RenderFrame(int index, const Camera& target, const TextureSet& texture) {
  const Clock::time_point start = Clock::now();
  ViewerFrame frame;
  frame.index = index;
  frame.cam_from_world = target.cam_from_world();
  frame.ideal_set = texture.ideal;
  frame.mean_rank = texture.mean_rank;
  std::vector<ReferenceView> refs;
  for (size_t slot = 0; slot < texture.images.size(); ++slot) {
    const ReferenceImage& image = manifest_.images[texture.images[slot].value()];
    frame.texture.push_back(image.name);
    const auto* cached = static_cast<const CachedImage*>(texture.payloads[slot].get());
    if (cached == nullptr || cached->bgr.empty()) continue;
    refs.push_back(
        {image.id, manifest_.CameraOf(image), cached->bgr, cached->depth, cached->confidence});
    refs.back().name = image.name;
    refs.back().provenance = cached->provenance;
    refs.back().mesh_depth = cached->mesh_depth;
    refs.back().seen_mesh_depth = cached->seen_mesh_depth;
    refs.back().no_surface_distance = cached->no_surface_distance;
    refs.back().background_bgr = cached->background_bgr;
  }
  // A reference without its depth map is still used: where `depth` is asked
  // for and one is missing, `auto` decides (the epipolar search).
  RenderOptions render = render_;
  const bool all_depth = std::all_of(refs.begin(), refs.end(),
                                     [](const ReferenceView& ref) { return !ref.depth.empty(); });
  if (render.method == RenderMethod::kDepth && !all_depth) render.method = RenderMethod::kAuto;
  const absl::StatusOr<RenderResult> result =
      refs.empty() ? absl::UnavailableError("no reference has arrived")
                   : RenderView(target, refs, render);
  if (result.ok()) {
    frame.bgr = result->bgr;
    frame.method = RenderMethodName(result->method);
    frame.filled = result->filled;
    frame.uncovered = 1 - Coverage(result->coverage);
    frame.ideal = frame.ideal_set && frame.filled <= kMostFilledOfIdeal;
  } else {
    frame.bgr = cv::Mat::zeros(target.height(), target.width(), CV_8UC3);
    frame.method = absl::StrCat("none: ", result.status().message());
  }
  frame.ms = Ms(Clock::now() - start);
  service_->Rendered();
  const FetcherStats stats = FetchStats();
  frame.requests_in_flight = stats.images - stats.arrived - stats.failed - stats.cancels;
  frame.bytes_fetched = stats.bytes;
  std::map<std::string, uint64_t> by_source;
  for (const SourceStats& source : stats.sources) by_source[source.peer_id] += source.bytes;
  frame.bytes_by_source.assign(by_source.begin(), by_source.end());
  std::sort(frame.bytes_by_source.begin(), frame.bytes_by_source.end(),
            [](const auto& a, const auto& b) { return a.second > b.second; });
  return frame;
}

absl::StatusOr<ViewerSummary> ViewerSession::Run(const FrameCallback& on_frame) {
  std::optional<ViewRequest> request = options_.next_pose(0, manifest_);
  if (!request) return absl::InvalidArgumentError("the camera path is empty");
  WaitForFirstTexture(TargetOf(*request));
  const double startup_ms = Ms(Clock::now() - joined_);

  FrameStatistics statistics;
  FramePacer pacer(options_.fps, Clock::now());
  Clock::time_point last_shown;
  for (int index = 0; request; request = options_.next_pose(++index, manifest_)) {
    const Camera target = TargetOf(*request);
    ViewerFrame frame = RenderFrame(index, target, *TextureFor(target));
    std::this_thread::sleep_until(pacer.Show(Clock::now()));
    const Clock::time_point shown = Clock::now();
    frame.interval_ms = index == 0 ? 0 : Ms(shown - last_shown);
    last_shown = shown;
    IBR_RETURN_IF_ERROR(on_frame(frame));
    statistics.Add(frame);
  }

  ViewerSummary summary = statistics.Summary();
  summary.scene_id = scene_id_;
  summary.startup_ms = startup_ms;
  service_.reset();  // cancels what is in flight, so that the fetcher counts it
  AddFetches(FetchStats(), summary);
  Stop();
  return summary;
}

void ViewerSession::Stop() {
  service_.reset();
  fetcher_ = nullptr;
  grpc_fetcher_.reset();
  disk_fetcher_.reset();
  announcer_.reset();  // leaves the swarm
  if (server_ != nullptr) {
    server_->Shutdown(absl::Seconds(1));
    server_.reset();
  }
}

}  // namespace

Intrinsics ScaledIntrinsics(const Intrinsics& intrinsics, int width) {
  if (width <= 0 || width == intrinsics.width) return intrinsics;
  const double s = static_cast<double>(width) / intrinsics.width;
  return Intrinsics{intrinsics.fx * s,
                    intrinsics.fy * s,
                    intrinsics.cx * s,
                    intrinsics.cy * s,
                    width,
                    std::max(1, static_cast<int>(std::lround(intrinsics.height * s)))};
}

FramePacer::FramePacer(double fps, Clock::time_point start)
    : period_(fps > 0 ? std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(1 / fps))
                      : Clock::duration::zero()),
      slot_(start) {}

FramePacer::Clock::time_point FramePacer::Show(Clock::time_point ready) {
  slot_ += period_;
  const Clock::time_point shown = std::max(ready, slot_);
  if (shown > slot_ + period_) slot_ = shown;  // late: do not try to catch up
  return shown;
}

void FrameExchange::Post(const ViewRequest& request, Clock::time_point posted) {
  {
    std::lock_guard lock(mutex_);
    view_ = request;
    view_posted_ = posted;
  }
  posted_.notify_one();
}

std::optional<ViewRequest> FrameExchange::Take() {
  std::unique_lock lock(mutex_);
  posted_.wait(lock, [this] { return closed_ || view_.has_value(); });
  if (closed_) return std::nullopt;
  taken_posted_ = view_posted_;
  return std::exchange(view_, std::nullopt);
}

void FrameExchange::Publish(ViewerFrame frame) {
  std::lock_guard lock(mutex_);
  frame_ = Published{std::move(frame), taken_posted_};
}

std::optional<FrameExchange::Published> FrameExchange::TakeFrame() {
  std::lock_guard lock(mutex_);
  return std::exchange(frame_, std::nullopt);
}

void FrameExchange::Close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  posted_.notify_all();
}

bool FrameExchange::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

void FrameStatistics::Add(const ViewerFrame& frame) {
  frame_ms_.push_back(frame.ms);
  if (frame.index > 0) interval_ms_.push_back(frame.interval_ms);
  rank_sum_ += frame.mean_rank;
  ideal_frames_ += frame.ideal;
  ideal_set_frames_ += frame.ideal_set;
  filled_sum_ += frame.filled;
  ++methods_[frame.method.substr(0, frame.method.find(':'))];
}

ViewerSummary FrameStatistics::Summary() const {
  ViewerSummary summary;
  summary.frames = static_cast<int>(frame_ms_.size());
  summary.frame_ms_p50 = Quantile(frame_ms_, 0.5);
  summary.frame_ms_p99 = Quantile(frame_ms_, 0.99);
  summary.fps_p50 = summary.frame_ms_p50 > 0 ? 1000 / summary.frame_ms_p50 : 0;
  summary.fps_p99 = summary.frame_ms_p99 > 0 ? 1000 / summary.frame_ms_p99 : 0;
  summary.interval_ms_p50 = Quantile(interval_ms_, 0.5);
  summary.interval_ms_p99 = Quantile(interval_ms_, 0.99);
  if (summary.frames > 0) {
    summary.mean_rank = rank_sum_ / summary.frames;
    summary.ideal_share = static_cast<double>(ideal_frames_) / summary.frames;
    summary.ideal_set_share = static_cast<double>(ideal_set_frames_) / summary.frames;
    summary.filled_mean = filled_sum_ / summary.frames;
  }
  summary.methods = methods_;
  return summary;
}

namespace {

double CappedPsnr(double db) { return std::min(db, 100.0); }

}  // namespace

double ViewerSummary::PsnrMean() const {
  double sum = 0;
  for (double db : psnr) sum += CappedPsnr(db);
  return psnr.empty() ? 0 : sum / psnr.size();
}

double ViewerSummary::PsnrMin() const {
  return psnr.empty() ? 0 : CappedPsnr(*std::min_element(psnr.begin(), psnr.end()));
}

double ViewerSummary::SsimMean() const {
  double sum = 0;
  for (double value : ssim) sum += value;
  return ssim.empty() ? 0 : sum / ssim.size();
}

double ViewerSummary::SsimMin() const {
  return ssim.empty() ? 0 : *std::min_element(ssim.begin(), ssim.end());
}

std::string ViewerSummary::ToJson() const {
  std::string json = "{\n";
  absl::StrAppendFormat(&json, "  \"scene_id\": %s,\n", JsonString(scene_id));
  absl::StrAppendFormat(&json, "  \"frames\": %d,\n", frames);
  absl::StrAppendFormat(&json, "  \"startup_ms\": %.3f,\n", startup_ms);
  absl::StrAppendFormat(&json, "  \"frame_ms_p50\": %.3f,\n  \"frame_ms_p99\": %.3f,\n",
                        frame_ms_p50, frame_ms_p99);
  absl::StrAppendFormat(&json, "  \"fps_p50\": %.3f,\n  \"fps_p99\": %.3f,\n", fps_p50, fps_p99);
  absl::StrAppendFormat(&json, "  \"interval_ms_p50\": %.3f,\n  \"interval_ms_p99\": %.3f,\n",
                        interval_ms_p50, interval_ms_p99);
  absl::StrAppendFormat(&json,
                        "  \"requests\": %d,\n  \"retries\": %d,\n  \"cancels\": %d,\n"
                        "  \"failed\": %d,\n",
                        requests, retries, cancels, failed);
  absl::StrAppendFormat(&json,
                        "  \"mean_rank\": %.4f,\n  \"ideal_share\": %.4f,\n"
                        "  \"ideal_set_share\": %.4f,\n  \"filled_mean\": %.4f,\n",
                        mean_rank, ideal_share, ideal_set_share, filled_mean);
  json += "  \"bytes_per_source\": {";
  bool first = true;
  for (const auto& [source, bytes] : bytes_per_source) {
    absl::StrAppendFormat(&json, "%s%s: %d", first ? "" : ", ", JsonString(source), bytes);
    first = false;
  }
  json += "},\n  \"methods\": {";
  first = true;
  for (const auto& [method, count] : methods) {
    absl::StrAppendFormat(&json, "%s%s: %d", first ? "" : ", ", JsonString(method), count);
    first = false;
  }
  json += "}";
  if (display_frames > 0) {
    absl::StrAppendFormat(&json, ",\n  \"display_frames\": %d,\n", display_frames);
    absl::StrAppendFormat(&json,
                          "  \"display_interval_ms_p50\": %.3f,\n  \"display_interval_ms_p99\": "
                          "%.3f,\n",
                          display_interval_ms_p50, display_interval_ms_p99);
    absl::StrAppendFormat(&json, "  \"display_age_ms_p50\": %.3f,\n  \"display_age_ms_p99\": %.3f",
                          display_age_ms_p50, display_age_ms_p99);
  }
  if (!psnr.empty()) {
    absl::StrAppendFormat(&json, ",\n  \"psnr_mean\": %.3f,\n  \"ssim_mean\": %.4f,\n", PsnrMean(),
                          SsimMean());
    absl::StrAppendFormat(&json, "  \"psnr_min\": %.3f,\n  \"ssim_min\": %.4f,\n", PsnrMin(),
                          SsimMin());
    json += "  \"psnr\": [";
    for (size_t i = 0; i < psnr.size(); ++i) {
      absl::StrAppendFormat(&json, "%s%.2f", i == 0 ? "" : ", ", CappedPsnr(psnr[i]));
    }
    json += "],\n  \"ssim\": [";
    for (size_t i = 0; i < ssim.size(); ++i) {
      absl::StrAppendFormat(&json, "%s%.4f", i == 0 ? "" : ", ", ssim[i]);
    }
    json += "]";
  }
  json += "\n}\n";
  return json;
}

absl::StatusOr<ViewerSummary> RunViewer(const ViewerOptions& options,
                                        const FrameCallback& on_frame) {
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<ViewerSession> session, options.scene_dir.empty()
                                                                   ? ViewerSession::Join(options)
                                                                   : ViewerSession::Open(options));
  return session->Run(on_frame);
}

}  // namespace ibr
