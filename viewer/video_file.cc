#include "viewer/video_file.h"

#include <system_error>
#include <utility>

#include <glog/logging.h>
#include <opencv2/videoio.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace ibr {

namespace fs = std::filesystem;

std::string CodecName(const std::string& fourcc) {
  if (fourcc == "avc1" || fourcc == "H264" || fourcc == "h264") return "H.264";
  if (fourcc == "mp4v") return "MPEG-4 Part 2";
  return fourcc;
}

VideoFile::VideoFile(fs::path path, double fps, std::vector<std::string> codecs)
    : path_(std::move(path)),
      staged_(path_.parent_path() / absl::StrCat(".", path_.filename().string(), ".tmp.mp4")),
      fps_(fps),
      codecs_(std::move(codecs)),
      writer_(std::make_unique<cv::VideoWriter>()) {}

VideoFile::VideoFile(VideoFile&& other) noexcept = default;

VideoFile::~VideoFile() {
  if (writer_ == nullptr || !writer_->isOpened()) return;
  writer_->release();
  std::error_code ignored;
  fs::remove(staged_, ignored);
}

absl::Status VideoFile::Open(cv::Size size) {
  for (const std::string& fourcc : codecs_) {
    if (fourcc.size() != 4) return absl::InvalidArgumentError("not a FourCC: " + fourcc);
    // FFmpeg's, explicitly: the other back ends write no H.264 in MP4.
    writer_->open(staged_.string(), cv::CAP_FFMPEG,
                  cv::VideoWriter::fourcc(fourcc[0], fourcc[1], fourcc[2], fourcc[3]), fps_, size);
    if (writer_->isOpened()) {
      codec_ = fourcc;
      size_ = size;
      if (fourcc != codecs_.front()) {
        LOG(WARNING) << "this OpenCV/FFmpeg cannot encode " << CodecName(codecs_.front()) << "; "
                     << path_.string() << " is " << CodecName(fourcc)
                     << ", which browsers may not play";
      }
      return absl::OkStatus();
    }
  }
  return absl::InternalError(absl::StrCat("OpenCV cannot write a video (",
                                          absl::StrJoin(codecs_, ", "), ") to ", staged_.string()));
}

absl::Status VideoFile::Add(const cv::Mat& bgr) {
  if (codecs_.empty()) return absl::InvalidArgumentError("no video codec to try");
  if (!writer_->isOpened()) {
    if (absl::Status opened = Open(bgr.size()); !opened.ok()) return opened;
  } else if (bgr.size() != size_) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: a %dx%d frame in a %dx%d video",
                                                      path_.string(), bgr.cols, bgr.rows,
                                                      size_.width, size_.height));
  }
  writer_->write(bgr);
  return absl::OkStatus();
}

absl::Status VideoFile::Finish() {
  if (!writer_->isOpened()) return absl::OkStatus();
  writer_->release();
  std::error_code error;
  fs::rename(staged_, path_, error);
  if (error) return absl::InternalError(absl::StrCat(path_.string(), ": ", error.message()));
  return absl::OkStatus();
}

}  // namespace ibr
