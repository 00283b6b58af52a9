#include "viewer/recorder.h"

#include <system_error>
#include <utility>

#include <glog/logging.h>
#include <opencv2/videoio.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/io/camera_path.h"
#include "scene/io/image_io.h"

namespace ibr {

namespace fs = std::filesystem;

std::string CodecName(const std::string& fourcc) {
  if (fourcc == "avc1" || fourcc == "H264" || fourcc == "h264") return "H.264";
  if (fourcc == "mp4v") return "MPEG-4 Part 2";
  return fourcc;
}

absl::StatusOr<Recorder> Recorder::Create(RecorderOptions options) {
  if (options.codecs.empty()) return absl::InvalidArgumentError("no video codec to try");
  for (const fs::path& dir : {options.out, options.frames_dir}) {
    if (dir.empty()) continue;
    std::error_code error;
    fs::create_directories(dir, error);
    if (error) return absl::InternalError(absl::StrCat(dir.string(), ": ", error.message()));
  }
  return Recorder(std::move(options));
}

Recorder::Recorder(RecorderOptions options)
    : options_(std::move(options)),
      staged_video_(options_.out / ("." + options_.video + ".tmp.mp4")),
      video_(std::make_unique<cv::VideoWriter>()),
      csv_("frame,ms,ideal,ideal_set,filled,mean_rank,method,texture\n") {}

Recorder::Recorder(Recorder&& other) noexcept = default;

Recorder::~Recorder() {
  if (video_ == nullptr || !video_->isOpened()) return;
  video_->release();
  std::error_code ignored;
  fs::remove(staged_video_, ignored);
}

absl::Status Recorder::OpenVideo(cv::Size size) {
  for (const std::string& fourcc : options_.codecs) {
    if (fourcc.size() != 4) return absl::InvalidArgumentError("not a FourCC: " + fourcc);
    // FFmpeg's, explicitly: the other back ends write no H.264 in MP4.
    video_->open(staged_video_.string(), cv::CAP_FFMPEG,
                 cv::VideoWriter::fourcc(fourcc[0], fourcc[1], fourcc[2], fourcc[3]), options_.fps,
                 size);
    if (video_->isOpened()) {
      codec_ = fourcc;
      if (fourcc != options_.codecs.front()) {
        LOG(WARNING) << "this OpenCV/FFmpeg cannot encode " << CodecName(options_.codecs.front())
                     << "; " << options_.video << " is " << CodecName(fourcc)
                     << ", which browsers may not play";
      }
      return absl::OkStatus();
    }
  }
  return absl::InternalError(absl::StrCat("OpenCV cannot write a video (",
                                          absl::StrJoin(options_.codecs, ", "), ") to ",
                                          staged_video_.string()));
}

absl::Status Recorder::Add(const ViewerFrame& frame) {
  if (!video_->isOpened()) IBR_RETURN_IF_ERROR(OpenVideo(frame.bgr.size()));
  video_->write(frame.bgr);
  if (!options_.frames_dir.empty()) {
    IBR_ASSIGN_OR_RETURN(std::string png, EncodeImage(frame.bgr, ImageEncoding::kPng));
    IBR_RETURN_IF_ERROR(
        WriteFileAtomic(options_.frames_dir / absl::StrFormat("frame-%05d.png", frame.index), png));
  }
  // The method without auto's reason, which may hold commas.
  absl::StrAppendFormat(&csv_, "%d,%.3f,%d,%d,%.4f,%.3f,%s,%s\n", frame.index, frame.ms,
                        frame.ideal, frame.ideal_set, frame.filled, frame.mean_rank,
                        frame.method.substr(0, frame.method.find(':')),
                        absl::StrJoin(frame.texture, " "));
  poses_.push_back(frame.cam_from_world);
  return absl::OkStatus();
}

absl::Status Recorder::Finish(const ViewerSummary& summary) {
  if (video_->isOpened()) {
    video_->release();
    std::error_code error;
    fs::rename(staged_video_, options_.out / options_.video, error);
    if (error) return absl::InternalError(absl::StrCat(options_.video, ": ", error.message()));
  }
  IBR_RETURN_IF_ERROR(WriteFileAtomic(options_.out / "frames.csv", csv_));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(options_.out / "summary.json", summary.ToJson()));
  if (!options_.camera_path.empty()) {
    IBR_RETURN_IF_ERROR(WriteCameraPath(options_.camera_path, poses_));
  }
  return absl::OkStatus();
}

}  // namespace ibr
