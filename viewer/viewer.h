#ifndef IBR_VIEWER_VIEWER_H_
#define IBR_VIEWER_VIEWER_H_

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "render/renderer.h"
#include "scene/camera.h"
#include "scene/scene.h"

namespace ibr {

// The next frame to render: where from, and at what size.
struct ViewRequest {
  ViewRequest(const Rigid3d& cam_from_world, int width = 0)  // NOLINT: a pose is a request
      : cam_from_world(cam_from_world), width(width) {}
  Rigid3d cam_from_world;
  int width = 0;  // of the rendered view, pixels (the height follows); 0: ViewerOptions::width
};

struct ViewerOptions {
  std::string tracker;     // host:port
  std::string scene_id;    // or, if empty,
  std::string scene_name;  // the scene's name at the tracker
  // Or a scene directory flown locally: no tracker, no server, the
  // references read from it (DiskFetcher) into the same buffer.
  std::filesystem::path scene_dir;
  // The next view to render, given the frame number and the scene; nullopt
  // ends the session. Called on the render thread.
  std::function<std::optional<ViewRequest>(int frame, const SceneManifest& manifest)> next_pose;
  int width = 0;         // of the virtual camera (the scene camera's intrinsics scaled); 0: as is
  RenderOptions render;  // method etc.; refs = texture slots; depth range from the scene
  int communication_slots = 6;
  int prefetch = 1;  // images past the ideal set also fetched (BufferManagerOptions)
  std::string policy = "lookahead";
  int max_in_flight = 4;
  std::string listen = "127.0.0.1:0";  // where the viewer serves its cache
  std::string advertise;               // the host others reach it at (default: the listen host, or
                                       // 127.0.0.1 for a wildcard)
  std::string peer_id;                 // default: viewer-<pid>
  double startup_wait_s = 10;          // before the first frame, for the first texture set
  // Frames are shown at this rate (a display's pace): a frame that renders
  // faster waits for its slot, a slower one is late. 0: as fast as possible.
  double fps = 10;
};

// The share of a frame's pixels filled rather than seen above which it is
// not called ideal.
constexpr double kMostFilledOfIdeal = 0.05;

// One rendered frame, as the render thread saw it.
struct ViewerFrame {
  int index = 0;
  Rigid3d cam_from_world;
  cv::Mat bgr;             // black when nothing had arrived or rendering failed
  double ms = 0;           // render time of the frame
  double interval_ms = 0;  // since the previous frame was shown
  // The buffer's measure of the texture set under this viewpoint's ranking
  // (TextureSet, BufferManager::Quality): the ideal set, and its mean rank
  // with empty slots counting worst. `ideal` is the frame's: the ideal set,
  // and at most kMostFilledOfIdeal of its pixels filled rather than seen
  // (RenderResult::filled).
  bool ideal_set = false;
  bool ideal = false;
  double filled = 0;     // RenderResult::filled
  double uncovered = 0;  // the share of the pixels no reference covers (RenderResult::coverage)
  double mean_rank = 0;
  std::vector<std::string> texture;  // the texture set, by image name (as the files are named)
  std::string method;                // what ran, and why (auto)
  int requests_in_flight = 0;
  uint64_t bytes_fetched = 0;  // by the viewer so far, images and depth maps
  // The same by the peer that sent them (the disk's, "disk"), most first.
  std::vector<std::pair<std::string, uint64_t>> bytes_by_source;
};

struct ViewerSummary {
  std::string scene_id;
  int frames = 0;
  double startup_ms = 0;                            // joining until the first texture set
  double frame_ms_p50 = 0, frame_ms_p99 = 0;        // render time per frame
  double fps_p50 = 0, fps_p99 = 0;                  // 1000 / the render times above
  double interval_ms_p50 = 0, interval_ms_p99 = 0;  // between frames shown
  int64_t requests = 0, retries = 0, cancels = 0, failed = 0;
  double mean_rank = 0;
  double ideal_share = 0;      // of frames ideal (ViewerFrame::ideal)
  double ideal_set_share = 0;  // of frames whose texture set was ideal, the buffer's measure
  double filled_mean = 0;      // of ViewerFrame::filled over the frames
  std::map<std::string, uint64_t> bytes_per_source;  // by peer id
  std::map<std::string, int> methods;                // frames per method
  // Where a window showed the frames on a thread of its own (FlightWindow):
  // the frames it showed (a rendered frame stays up until a newer one is
  // ready, so there are more of them than rendered frames when rendering is
  // slower than the display), the interval between them, and the age of the
  // frame shown, from the moment its view was posted. 0 display frames: no window.
  int display_frames = 0;
  double display_interval_ms_p50 = 0, display_interval_ms_p99 = 0;
  double display_age_ms_p50 = 0, display_age_ms_p99 = 0;
  // Quality of each frame against its ground truth, where the caller has one
  // (the demo ray-casts its synthetic scene): PSNR in dB, SSIM; empty: none.
  std::vector<double> psnr, ssim;
  // Their means and minima, each PSNR capped at 100 dB (identical images have
  // an infinite PSNR, which JSON cannot hold); 0 when there are none.
  double PsnrMean() const;
  double PsnrMin() const;
  double SsimMean() const;
  double SsimMin() const;
  std::string ToJson() const;
};

// The virtual camera's intrinsics: `intrinsics` scaled to `width` pixels (the
// height rounded, at least 1); unchanged for width 0 or their own width.
Intrinsics ScaledIntrinsics(const Intrinsics& intrinsics, int width);

// Paces frames as a display does (ViewerOptions::fps). Each frame has a slot
// one period after the previous frame's: a frame ready before its slot is
// shown at the slot, a later one at once; one more than a period late moves
// the slots to its time, so that the next frames do not rush to catch up.
class FramePacer {
 public:
  using Clock = std::chrono::steady_clock;
  // The first slot is one period after `start`; fps 0: no pacing.
  FramePacer(double fps, Clock::time_point start);
  // When the next frame, ready at `ready`, is to be shown.
  Clock::time_point Show(Clock::time_point ready);

 private:
  Clock::duration period_;
  Clock::time_point slot_;  // the previous frame's
};

// Between a display's thread and the render thread, when they are two (a
// window that keeps showing and flying while a frame renders): the display
// posts the view to render next into a single slot, a newer view replacing one
// not yet taken; the render thread takes the latest, renders it and publishes
// the frame into a slot of its own, from which the display takes the newest
// frame. So the display never waits for rendering, and rendering always
// starts from the newest view. Either side may close it.
class FrameExchange {
 public:
  using Clock = std::chrono::steady_clock;
  // A rendered frame and when the view it was rendered from was posted.
  struct Published {
    ViewerFrame frame;
    Clock::time_point posted;
  };

  // Display: the view to render next, posted at `posted`.
  void Post(const ViewRequest& request, Clock::time_point posted);
  // Render thread: waits for a view posted since the last Take and takes it;
  // nullopt once closed.
  std::optional<ViewRequest> Take();
  // Render thread: the frame of the view last taken, replacing one the
  // display has not taken.
  void Publish(ViewerFrame frame);
  // Display: the newest frame published since the last call, if any.
  std::optional<Published> TakeFrame();
  // No more views: Take returns nullopt from now on (it wakes a waiting one).
  void Close();
  bool closed() const;

 private:
  mutable std::mutex mutex_;  // guards the fields below
  std::condition_variable posted_;
  std::optional<ViewRequest> view_;
  Clock::time_point view_posted_;
  Clock::time_point taken_posted_;  // of the view last taken
  std::optional<Published> frame_;
  bool closed_ = false;
};

// The frames' part of a ViewerSummary, gathered frame by frame.
class FrameStatistics {
 public:
  void Add(const ViewerFrame& frame);
  // frames, the render time and interval percentiles (the first frame has no
  // interval), fps, mean_rank and ideal_share (means over the frames) and
  // methods (by the method's name, before any ':'); the rest is left empty.
  ViewerSummary Summary() const;

 private:
  std::vector<double> frame_ms_;
  std::vector<double> interval_ms_;
  double rank_sum_ = 0;
  int ideal_frames_ = 0, ideal_set_frames_ = 0;
  double filled_sum_ = 0;
  std::map<std::string, int> methods_;
};

// Joins the scene as a viewer: fetches the manifest from the tracker (checked
// against its id), announces itself (role viewer) and serves every image it
// has fetched (with `scene_dir`: reads the scene, and neither announces nor
// serves), and runs the three parallel tasks of thesis §4.3.1: the buffer
// service on its thread, the gRPC fetcher on its workers, rendering on the
// calling thread. The render thread never waits on the network: a frame whose
// ideal set has not arrived is rendered from what is present, and says so in
// its ViewerFrame. `on_frame` gets every frame (write it, show it); an error
// from it ends the session.
absl::StatusOr<ViewerSummary> RunViewer(
    const ViewerOptions& options, const std::function<absl::Status(const ViewerFrame&)>& on_frame);

}  // namespace ibr

#endif  // IBR_VIEWER_VIEWER_H_
