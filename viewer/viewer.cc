#include "viewer/viewer.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include <glog/logging.h>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "common/fs.h"
#include "proto/rpc.h"
#include "common/stats.h"
#include "common/status.h"
#include "peer/announcer.h"
#include "buffer/buffer_service.h"
#include "peer/grpc_fetcher.h"
#include "peer/image_store.h"
#include "peer/peer_service.h"
#include "peer/tracker_client.h"
#include "scene/io/colmap.h"
#include "scene/io/image_io.h"
#include "scene/ranking.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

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
  std::shared_ptr<const std::string> bytes;
  cv::Mat bgr;
};

}  // namespace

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
  absl::StrAppendFormat(&json, "  \"mean_rank\": %.4f,\n  \"ideal_share\": %.4f,\n", mean_rank,
                        ideal_share);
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
  json += "}\n}\n";
  return json;
}

absl::StatusOr<ViewerSummary> RunViewer(
    const ViewerOptions& options, const std::function<absl::Status(const ViewerFrame&)>& on_frame) {
  const Clock::time_point joined = Clock::now();
  IBR_ASSIGN_OR_RETURN(auto scene,
                       GetSceneFromTracker(options.tracker, options.scene_id, options.scene_name));
  const SceneManifest& manifest = scene.second;
  const int n = static_cast<int>(manifest.images.size());
  const int k = std::clamp(options.render.refs, 1, n);
  const std::string peer_id =
      options.peer_id.empty() ? absl::StrCat("viewer-", getpid()) : options.peer_id;

  // Serve the cache: every image this viewer fetched.
  ImageStore store(manifest);
  PeerServiceOptions serve;
  serve.peer_id = peer_id;
  PeerService peer_service(&store, serve);
  grpc::ServerBuilder builder;
  ConfigureServer(builder);
  builder.RegisterService(&peer_service);
  int port = 0;
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<grpc::Server> server,
                       StartServer(builder, options.listen, &port));
  AnnouncerOptions announce;
  announce.tracker = options.tracker;
  announce.manifest = manifest;
  announce.peer_id = peer_id;
  announce.address = options.advertise.empty()
                         ? AdvertisedAddress(options.listen, port, "127.0.0.1")
                         : absl::StrCat(options.advertise, ":", port);
  announce.role = v1::ROLE_VIEWER;
  announce.held = [&store] { return store.Held(); };
  announce.load = [&peer_service] { return peer_service.load(); };
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<Announcer> announcer, Announcer::Start(announce));

  // The fetcher decodes on its workers, so the render thread gets images ready to use.
  GrpcFetcherOptions fetch;
  fetch.tracker = options.tracker;
  fetch.manifest = manifest;
  fetch.self_peer_id = peer_id;
  fetch.max_in_flight = options.max_in_flight;
  fetch.make_payload = [&](ImageId id, std::shared_ptr<const std::string> bytes) {
    auto cached = std::make_shared<CachedImage>();
    const ReferenceImage& image = *manifest.FindImage(id);
    absl::StatusOr<cv::Mat> bgr = DecodeImage(*bytes, image.name);
    if (bgr.ok()) cached->bgr = *bgr;
    if (absl::Status added = store.Add(id, bytes); added.ok()) {
      announcer->Notify();
    } else {
      LOG(WARNING) << added;
    }
    cached->bytes = std::move(bytes);
    return ImagePayload(std::shared_ptr<const CachedImage>(std::move(cached)));
  };
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<GrpcFetcher> fetcher, GrpcFetcher::Create(fetch));

  BufferServiceOptions buffer;
  buffer.buffer.texture_slots = k;
  buffer.buffer.communication_slots = options.communication_slots;
  buffer.buffer.prefetch = options.prefetch;
  buffer.policy = options.policy;
  for (const ReferenceImage& image : manifest.images) {
    buffer.references.push_back(ReferencePoseOf(image.cam_from_world));
  }
  buffer.weight = AngularWeight;
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<BufferService> service,
                       BufferService::Create(buffer, fetcher.get()));

  // The virtual camera: the scene's first camera, scaled to `width`.
  Intrinsics intrinsics = manifest.cameras.front().intrinsics;
  if (options.width > 0 && options.width != intrinsics.width) {
    const double s = static_cast<double>(options.width) / intrinsics.width;
    intrinsics = Intrinsics{intrinsics.fx * s, intrinsics.fy * s, intrinsics.cx * s,
                            intrinsics.cy * s, options.width,
                            std::max(1, static_cast<int>(std::lround(intrinsics.height * s)))};
  }
  const double focus = std::sqrt(manifest.depth_range.near * manifest.depth_range.far);
  RenderOptions render = options.render;
  render.refs = k;
  render.depth_range = manifest.depth_range;

  ViewerSummary summary;
  summary.scene_id = scene.first;
  std::optional<Rigid3d> pose = options.next_pose(0, manifest);
  if (!pose) return absl::InvalidArgumentError("the camera path is empty");
  // Start-up: the first viewpoint's texture set, as a player buffers before
  // playing; afterwards no frame waits.
  service->SetViewpoint(ViewOf(Camera(intrinsics, *pose), focus));
  const Clock::time_point wait_until =
      Clock::now() + std::chrono::milliseconds(static_cast<int>(options.startup_wait_s * 1000));
  while (Clock::now() < wait_until &&
         static_cast<int>(service->Texture()->images.size()) < k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  summary.startup_ms = Ms(Clock::now() - joined);

  std::vector<double> frame_ms, interval_ms;
  double rank_sum = 0;
  int ideal_frames = 0;
  const Clock::duration period =
      options.fps > 0 ? std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(1 / options.fps))
                      : Clock::duration::zero();
  Clock::time_point slot = Clock::now(), last_shown = Clock::now();
  for (int index = 0; pose; pose = options.next_pose(++index, manifest)) {
    const Camera target(intrinsics, *pose);
    const Viewpoint view = ViewOf(target, focus);
    service->SetViewpoint(view);
    // The buffer manager's step for this viewpoint (promote what has arrived):
    // local work on its thread, microseconds; nothing here waits on the network.
    service->WaitIdle();
    const Clock::time_point start = Clock::now();
    const std::shared_ptr<const TextureSet> texture = service->Texture();
    std::vector<ReferenceView> refs;
    ViewerFrame frame;
    frame.index = index;
    frame.cam_from_world = *pose;
    for (size_t slot = 0; slot < texture->images.size(); ++slot) {
      const auto* cached = static_cast<const CachedImage*>(texture->payloads[slot].get());
      const ReferenceImage& image = manifest.images[texture->images[slot].value()];
      frame.texture.push_back(image.id);
      if (cached == nullptr || cached->bgr.empty()) continue;
      refs.push_back({image.id, manifest.CameraOf(image), cached->bgr});
    }
    if (refs.empty()) {
      frame.bgr = cv::Mat::zeros(intrinsics.height, intrinsics.width, CV_8UC3);
      frame.method = "none: no reference has arrived";
    } else {
      absl::StatusOr<RenderResult> result = RenderView(target, refs, render);
      if (result.ok()) {
        frame.bgr = result->bgr;
        frame.method = RenderMethodName(result->method);
      } else {
        frame.bgr = cv::Mat::zeros(intrinsics.height, intrinsics.width, CV_8UC3);
        frame.method = absl::StrCat("none: ", result.status().message());
      }
    }
    frame.ms = Ms(Clock::now() - start);
    service->Rendered();

    const Ranking ranking(view, buffer.references, AngularWeight);
    int ranks = 0;
    frame.ideal = static_cast<int>(texture->images.size()) == k;
    for (RefIndex image : texture->images) {
      ranks += ranking.rank(image);
      frame.ideal &= ranking.rank(image) <= k;
    }
    frame.mean_rank =
        static_cast<double>(ranks + (k - static_cast<int>(texture->images.size())) * n) / k;
    const FetcherStats stats = fetcher->stats();
    frame.requests_in_flight = stats.images - stats.arrived - stats.failed - stats.cancels;
    slot += period;
    if (period > Clock::duration::zero()) std::this_thread::sleep_until(slot);
    const Clock::time_point shown = Clock::now();
    frame.interval_ms = index == 0 ? 0 : Ms(shown - last_shown);
    last_shown = shown;
    if (Clock::now() > slot + period) slot = Clock::now();  // late: do not try to catch up
    IBR_RETURN_IF_ERROR(on_frame(frame));

    frame_ms.push_back(frame.ms);
    if (index > 0) interval_ms.push_back(frame.interval_ms);
    rank_sum += frame.mean_rank;
    ideal_frames += frame.ideal;
    ++summary.methods[frame.method.substr(0, frame.method.find(':'))];
  }

  summary.frames = static_cast<int>(frame_ms.size());
  summary.frame_ms_p50 = Quantile(frame_ms, 0.5);
  summary.frame_ms_p99 = Quantile(frame_ms, 0.99);
  summary.fps_p50 = summary.frame_ms_p50 > 0 ? 1000 / summary.frame_ms_p50 : 0;
  summary.fps_p99 = summary.frame_ms_p99 > 0 ? 1000 / summary.frame_ms_p99 : 0;
  summary.interval_ms_p50 = Quantile(interval_ms, 0.5);
  summary.interval_ms_p99 = Quantile(interval_ms, 0.99);
  summary.mean_rank = summary.frames > 0 ? rank_sum / summary.frames : 0;
  summary.ideal_share = summary.frames > 0 ? static_cast<double>(ideal_frames) / summary.frames : 0;
  service.reset();  // stops the buffer thread; cancels what is in flight
  const FetcherStats stats = fetcher->stats();
  summary.requests = stats.requests;
  summary.retries = stats.retries;
  summary.cancels = stats.cancels;
  summary.failed = stats.failed;
  for (const SourceStats& s : stats.sources) summary.bytes_per_source[s.peer_id] += s.bytes;
  fetcher.reset();
  announcer->Stop();
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  return summary;
}

}  // namespace ibr
