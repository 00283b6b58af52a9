#ifndef IBR_VIEWER_RECORDER_H_
#define IBR_VIEWER_RECORDER_H_

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "scene/camera.h"
#include "viewer/video_file.h"
#include "viewer/viewer.h"

namespace ibr {

struct RecorderOptions {
  // The session's directory: gets the video, frames.csv and summary.json.
  // Created if needed.
  std::filesystem::path out;
  // Where each frame also goes as frame-NNNNN.png; empty: no PNGs (the video
  // has the frames). Created if needed.
  std::filesystem::path frames_dir;
  std::string video = "view.mp4";                  // the video's file name in `out`
  double fps = 10;                                 // the video's frame rate, frames per second
  std::vector<std::string> codecs = kVideoCodecs;  // to try, best first (VideoFile)
  // Where to save the poses of the frames as a camera path
  // (scene/io/camera_path.h), the path flown; empty: not saved.
  std::filesystem::path camera_path;
};

class Recorder {
 public:
  // Creates `options.out` and `options.frames_dir`.
  static absl::StatusOr<Recorder> Create(RecorderOptions options);
  Recorder(Recorder&& other) noexcept;
  Recorder& operator=(Recorder&&) = delete;
  Recorder(const Recorder&) = delete;
  // The staged video is removed when Finish was not reached.
  ~Recorder() = default;

  // Appends the frame to the video (opened at the first frame, at its size,
  // with the first codec that opens), writes its PNG if asked for, and keeps
  // its row of frames.csv and its pose.
  absl::Status Add(const ViewerFrame& frame);

  // Renames the video into place and writes frames.csv, summary.json and, if
  // asked for, the camera path.
  absl::Status Finish(const ViewerSummary& summary);

  // The FourCC the video is written with; empty before the first frame.
  const std::string& codec() const { return video_.codec(); }

 private:
  explicit Recorder(RecorderOptions options);

  RecorderOptions options_;
  VideoFile video_;
  std::string csv_;             // frames.csv so far
  std::vector<Rigid3d> poses_;  // cam_from_world of each frame
};

}  // namespace ibr

#endif  // IBR_VIEWER_RECORDER_H_
