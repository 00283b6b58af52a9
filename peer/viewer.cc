#include "peer/viewer.h"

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
#include "common/grpc_util.h"
#include "common/status.h"
#include "peer/announcer.h"
#include "peer/buffer_service.h"
#include "peer/grpc_fetcher.h"
#include "peer/image_store.h"
#include "peer/peer_service.h"
#include "peer/tracker_client.h"
#include "render/colmap.h"
#include "render/ranking.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

Rigid3d PoseAt(const Eigen::Vector3d& centre, const Eigen::Quaterniond& cam_from_world) {
  Rigid3d pose;
  pose.rotation = cam_from_world.normalized();
  pose.translation = -(pose.rotation * centre);
  return pose;
}

// A camera at `centre` looking along `forward`, with image y along `down`
// (projected to be orthogonal to forward).
Rigid3d LookAlong(const Eigen::Vector3d& centre, const Eigen::Vector3d& forward,
                  const Eigen::Vector3d& down) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = down.cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, y, z;
  return PoseAt(centre, Eigen::Quaterniond(world_from_cam.transpose()));
}

Viewpoint ViewOf(const Camera& camera, double focus_depth) {
  const ReferencePose pose = ReferencePoseOf(camera.cam_from_world());
  Viewpoint view;
  view.position = pose.centre;
  view.forward = pose.forward;
  view.focus_depth = focus_depth;
  return view;
}

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double position = q * (values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(position));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (position - lo) * (values[hi] - values[lo]);
}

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

absl::StatusOr<std::vector<Rigid3d>> ReadCameraPath(const fs::path& path) {
  std::vector<Rigid3d> poses;
  if (fs::is_directory(path) || path.filename() == "images.txt") {
    const fs::path dir = fs::is_directory(path) ? path : path.parent_path();
    IBR_ASSIGN_OR_RETURN(ColmapModel model, ReadColmapModel(dir));
    for (const ColmapImage& image : model.images) poses.push_back(image.cam_from_world);
  } else {
    IBR_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
    int line_number = 0;
    for (absl::string_view line : absl::StrSplit(text, '\n')) {
      ++line_number;
      line = absl::StripAsciiWhitespace(line);
      if (line.empty() || line[0] == '#') continue;
      std::vector<absl::string_view> fields =
          absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
      double v[7];
      if (fields.size() != 7) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "%s:%d: expected 7 numbers (qw qx qy qz tx ty tz), got %d fields", path.string(),
            line_number, fields.size()));
      }
      for (int i = 0; i < 7; ++i) {
        if (!absl::SimpleAtod(fields[i], &v[i]) || !std::isfinite(v[i])) {
          return absl::InvalidArgumentError(absl::StrFormat(
              "%s:%d: field %d is not a finite number: '%s'", path.string(), line_number, i + 1,
              fields[i]));
        }
      }
      const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
      if (std::abs(q.norm() - 1) > 1e-3) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "%s:%d: the quaternion's norm is %g, not 1", path.string(), line_number, q.norm()));
      }
      Rigid3d pose;
      pose.rotation = q.normalized();
      pose.translation = Eigen::Vector3d(v[4], v[5], v[6]);
      poses.push_back(pose);
    }
  }
  if (poses.empty()) return absl::InvalidArgumentError(path.string() + ": no pose in the path");
  return poses;
}

absl::Status WriteCameraPath(const fs::path& path, const std::vector<Rigid3d>& poses) {
  std::string text = "# ibr camera path: qw qx qy qz tx ty tz (cam_from_world), one pose per line\n";
  for (const Rigid3d& p : poses) {
    const Eigen::Quaterniond& q = p.rotation;
    absl::StrAppendFormat(&text, "%.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", q.w(), q.x(),
                          q.y(), q.z(), p.translation.x(), p.translation.y(), p.translation.z());
  }
  return WriteFileAtomic(path, text);
}

absl::StatusOr<std::vector<Rigid3d>> MakeWalk(const SceneManifest& manifest,
                                              const std::string& kind, int frames,
                                              uint64_t seed) {
  if (manifest.images.empty()) return absl::InvalidArgumentError("the scene has no image");
  if (frames < 1) return absl::InvalidArgumentError("a walk needs at least one frame");
  std::vector<Eigen::Vector3d> centres;
  Eigen::Vector3d mean_centre = Eigen::Vector3d::Zero(), mean_forward = Eigen::Vector3d::Zero(),
                  mean_down = Eigen::Vector3d::Zero();
  for (const ReferenceImage& image : manifest.images) {
    const ReferencePose pose = ReferencePoseOf(image.cam_from_world);
    centres.push_back(pose.centre);
    mean_centre += pose.centre;
    mean_forward += pose.forward;
    mean_down += image.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitY();
  }
  const double n = static_cast<double>(centres.size());
  mean_centre /= n;
  mean_forward.normalize();
  mean_down.normalize();
  const double focus =
      std::sqrt(manifest.depth_range.near * manifest.depth_range.far);
  std::vector<Rigid3d> poses;
  if (kind == "seed") {
    const int segments = std::max<int>(1, static_cast<int>(centres.size()) - 1);
    for (int f = 0; f < frames; ++f) {
      const double s = frames == 1 ? 0 : static_cast<double>(f) * segments / (frames - 1);
      const int i = std::min(static_cast<int>(s), segments - 1);
      const int j = std::min<int>(i + 1, static_cast<int>(centres.size()) - 1);
      const double t = s - i;
      const Eigen::Quaterniond qi = manifest.images[i].cam_from_world.rotation;
      const Eigen::Quaterniond qj = manifest.images[j].cam_from_world.rotation;
      poses.push_back(PoseAt((1 - t) * centres[i] + t * centres[j], qi.slerp(t, qj)));
    }
  } else if (kind == "orbit") {
    const Eigen::Vector3d target = mean_centre + focus * mean_forward;
    double radius = 0;
    for (const auto& c : centres) radius += (c - target).norm() / n;
    // The circle lies in the plane orthogonal to `down`, starting behind the
    // references' mean centre.
    Eigen::Vector3d u = mean_centre - target;
    u -= u.dot(mean_down) * mean_down;
    if (u.norm() < 1e-9) u = mean_down.unitOrthogonal();
    u.normalize();
    const Eigen::Vector3d v = mean_down.cross(u);
    const Eigen::Vector3d height = (mean_centre - target).dot(mean_down) * mean_down;
    for (int f = 0; f < frames; ++f) {
      const double a = 2 * M_PI * f / frames;
      const Eigen::Vector3d c = target + height + radius * (std::cos(a) * u + std::sin(a) * v);
      poses.push_back(LookAlong(c, target - c, mean_down));
    }
  } else if (kind == "random") {
    Eigen::Vector3d lo = centres[0], hi = centres[0];
    double baseline = 0;
    for (size_t i = 0; i < centres.size(); ++i) {
      lo = lo.cwiseMin(centres[i]);
      hi = hi.cwiseMax(centres[i]);
      double nearest = 1e300;
      for (size_t j = 0; j < centres.size(); ++j) {
        if (i != j) nearest = std::min(nearest, (centres[i] - centres[j]).norm());
      }
      if (centres.size() > 1) baseline += nearest / n;
    }
    if (baseline <= 0) baseline = 0.1 * focus;
    lo.array() -= baseline;
    hi.array() += baseline;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> turn(0, 0.15);
    std::uniform_real_distribution<double> uniform(0, 2 * M_PI);
    Eigen::Vector3d c = centres[0];
    const Eigen::Vector3d side = mean_down.cross(mean_forward).normalized();
    double heading = 0, direction = uniform(rng);
    for (int f = 0; f < frames; ++f) {
      const Eigen::Vector3d forward = std::cos(heading) * mean_forward + std::sin(heading) * side;
      poses.push_back(LookAlong(c, forward, mean_down));
      heading = std::clamp(heading + turn(rng), -0.5, 0.5);
      direction += turn(rng);
      Eigen::Vector3d next =
          c + 0.25 * baseline * (std::cos(direction) * mean_forward + std::sin(direction) * side);
      if ((next.array() < lo.array()).any() || (next.array() > hi.array()).any()) {
        direction += M_PI;  // turn back at the edge
        next = c;
      }
      c = next;
    }
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown walk '", kind, "' (seed, orbit or random)"));
  }
  return poses;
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
      const ReferenceImage& image = manifest.images[texture->images[slot]];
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
    for (int image : texture->images) {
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
  summary.frame_ms_p50 = Percentile(frame_ms, 0.5);
  summary.frame_ms_p99 = Percentile(frame_ms, 0.99);
  summary.fps_p50 = summary.frame_ms_p50 > 0 ? 1000 / summary.frame_ms_p50 : 0;
  summary.fps_p99 = summary.frame_ms_p99 > 0 ? 1000 / summary.frame_ms_p99 : 0;
  summary.interval_ms_p50 = Percentile(interval_ms, 0.5);
  summary.interval_ms_p99 = Percentile(interval_ms, 0.99);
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
