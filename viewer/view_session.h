#ifndef IBR_VIEWER_VIEW_SESSION_H_
#define IBR_VIEWER_VIEW_SESSION_H_

// A viewer's session as `ibr view` runs it: along a camera path or a
// generated walk, recorded (a video, frames.csv, summary.json, PNGs if asked
// for), or flown in a window; and its checks. Error messages name the
// settings by their `ibr view` flags, which is how a user gave them.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "viewer/demo_swarm.h"
#include "viewer/viewer.h"

namespace ibr {

// The render methods a viewer accepts: all of the renderer's but oracle,
// which needs the ground-truth depth of every frame.
inline constexpr char kViewMethods[] = "auto, depth, epipolar, planesweep, nearest or homography";

// A session's settings, one per flag of `ibr view`, with its defaults.
struct ViewSessionOptions {
  std::string tracker = "127.0.0.1:7700";
  // The scene: exactly one of its id (or a unique prefix of it) and its name
  // at the tracker, and a directory flown locally (ViewerOptions::scene_dir).
  std::string scene_id;
  std::string scene_name;
  std::string scene_dir;
  std::string path;  // a camera path file (scene/io/camera_path.h), or
  std::string walk;  // a generated path: a kind of MakeWalk (scene/walk.h)
  int frames = 120;  // of a generated walk
  uint64_t seed = 1;
  std::string out;
  bool force = false;        // replace an `out` that is not a previous ibr output
  bool save_frames = false;  // OUT/frames/frame-NNNNN.png
  std::string frames_dir;    // the PNGs elsewhere, a directory of their own
  bool window = false;
  std::string record;  // where to save the path flown; empty: not saved
  int width = 320;
  std::string method = "auto";
  int refs = 3;
  std::string policy = "lookahead";
  std::string video = "view.mp4";
  std::string listen = "127.0.0.1:0";
  std::string advertise;
  double fps = 10;  // display pace and video rate
  // The window's:
  double max_fps = 60;         // display frames per second at most; 0: the display's refresh
  double speed = 1.5;          // camera spacings per second at the start
  double render_scale = 0.25;  // rendered width / window width at the start
  // Whether there is a display to open a window on; a window needs one.
  bool display = true;
  // Gets each line the session has for its user on the way (a walk that
  // could not be made), without a newline.
  std::function<void(const std::string& line)> note = [](const std::string&) {};
};

// What a session made, for its caller to report.
struct ViewSessionResult {
  ViewerSummary summary;
  std::string codec;  // the video's FourCC (Recorder::codec); empty for a window
};

// The session's checks that need no network, before anything is written.
absl::Status CheckViewSession(const ViewSessionOptions& options);

// Runs a viewer along `options.path` or `options.walk`, or flown in a window,
// and records what it renders into `out` (a staged directory) and the frame
// PNGs, if `frames_dir` is not empty, there; `options.out` and its frames
// settings are not used. `peer_label` names the viewer (empty: viewer-<pid>).
// With a `truth`, scores every frame against it. A window's session writes
// `out`/summary.json, the path flown to `options.record` and what the
// window's keys ask for.
absl::StatusOr<ViewSessionResult> RecordViewSession(const ViewSessionOptions& options,
                                                    const std::string& peer_label,
                                                    const std::filesystem::path& out,
                                                    const std::filesystem::path& frames_dir,
                                                    const GroundTruth& truth);

// `ibr view`: the checked session into `options.out` (replaced whole, as
// OutputDir does), the PNGs into OUT/frames with `options.save_frames` or into
// `options.frames_dir`; both in place once the session succeeded.
absl::StatusOr<ViewSessionResult> RunViewSession(const ViewSessionOptions& options);

}  // namespace ibr

#endif  // IBR_VIEWER_VIEW_SESSION_H_
