#ifndef IBR_VIEWER_VIDEO_FILE_H_
#define IBR_VIEWER_VIDEO_FILE_H_

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/status.h"

namespace cv {
class VideoWriter;
}  // namespace cv

namespace ibr {

// The video codecs to try, as FourCCs, best first: H.264 (plays in browsers)
// where the platform's FFmpeg has an encoder, else MPEG-4 Part 2 (mp4v), with
// a warning. All in an MP4 container.
inline const std::vector<std::string> kVideoCodecs = {"avc1", "mp4v"};

// What a FourCC is, in words ("H.264").
std::string CodecName(const std::string& fourcc);

// A video being written: staged beside `path` and renamed into place by
// Finish, so that a run that fails or is stopped leaves no partial video.
class VideoFile {
 public:
  // Nothing is opened before the first frame, which sets the size.
  VideoFile(std::filesystem::path path, double fps, std::vector<std::string> codecs = kVideoCodecs);
  VideoFile(VideoFile&& other) noexcept;
  VideoFile& operator=(VideoFile&&) = delete;
  VideoFile(const VideoFile&) = delete;
  // Removes the staged video when Finish was not reached.
  ~VideoFile();

  // Appends a BGR frame (opening the video at the first, at its size, with
  // the first codec that opens); every frame must have the first's size.
  absl::Status Add(const cv::Mat& bgr);
  // Closes the video and renames it into place; without a frame, writes none.
  absl::Status Finish();

  // The FourCC the video is written with; empty before the first frame.
  const std::string& codec() const { return codec_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  absl::Status Open(cv::Size size);

  std::filesystem::path path_;
  std::filesystem::path staged_;
  double fps_;
  std::vector<std::string> codecs_;
  std::unique_ptr<cv::VideoWriter> writer_;  // null once moved from
  cv::Size size_;
  std::string codec_;
};

}  // namespace ibr

#endif  // IBR_VIEWER_VIDEO_FILE_H_
