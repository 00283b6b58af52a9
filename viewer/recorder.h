#ifndef IBR_VIEWER_RECORDER_H_
#define IBR_VIEWER_RECORDER_H_

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "scene/camera.h"
#include "viewer/viewer.h"

namespace cv {
class VideoWriter;
}  // namespace cv

namespace ibr {

struct RecorderOptions {
  // The session's directory: gets frames/frame-NNNNN.png, the video,
  // frames.csv and summary.json. Created if needed.
  std::filesystem::path out;
  std::string video = "view.mp4";  // the mp4v video's file name in `out`
  double fps = 10;                 // the video's frame rate, frames per second
  // Where to save the poses of the frames as a camera path
  // (scene/io/camera_path.h), the path flown; empty: not saved.
  std::filesystem::path camera_path;
};

// Writes what a viewer session rendered: each frame as it comes (its PNG, and
// the video), and at the end frames.csv (`frame,ms,ideal,mean_rank,method,
// texture`), summary.json and the camera path. Files are written atomically and
// the video is staged under a hidden name until Finish, so that a session that
// fails leaves no half-written file. Used from the render thread (RunViewer's
// on_frame), one frame after the other.
class Recorder {
 public:
  // Creates `options.out/frames`.
  static absl::StatusOr<Recorder> Create(RecorderOptions options);
  Recorder(Recorder&& other) noexcept;
  Recorder& operator=(Recorder&&) = delete;
  Recorder(const Recorder&) = delete;
  // Removes the staged video when Finish was not reached.
  ~Recorder();

  // Writes the frame's PNG, appends it to the video (opened at the first frame,
  // at its size) and keeps its row of frames.csv and its pose.
  absl::Status Add(const ViewerFrame& frame);

  // Renames the video into place and writes frames.csv, summary.json and, if
  // asked for, the camera path.
  absl::Status Finish(const ViewerSummary& summary);

 private:
  explicit Recorder(RecorderOptions options);

  RecorderOptions options_;
  std::filesystem::path staged_video_;      // the video until Finish
  std::unique_ptr<cv::VideoWriter> video_;  // null once moved from
  std::string csv_;                         // frames.csv so far
  std::vector<Rigid3d> poses_;              // cam_from_world of each frame
};

}  // namespace ibr

#endif  // IBR_VIEWER_RECORDER_H_
