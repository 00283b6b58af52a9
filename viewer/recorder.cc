#include "viewer/recorder.h"

#include <system_error>
#include <utility>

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

absl::StatusOr<Recorder> Recorder::Create(RecorderOptions options) {
  std::error_code error;
  fs::create_directories(options.out / "frames", error);
  if (error) return absl::InternalError(absl::StrCat(options.out.string(), ": ", error.message()));
  return Recorder(std::move(options));
}

Recorder::Recorder(RecorderOptions options)
    : options_(std::move(options)),
      staged_video_(options_.out / ("." + options_.video + ".tmp.mp4")),
      video_(std::make_unique<cv::VideoWriter>()),
      csv_("frame,ms,ideal,mean_rank,method,texture\n") {}

Recorder::Recorder(Recorder&& other) noexcept = default;

Recorder::~Recorder() {
  if (video_ == nullptr || !video_->isOpened()) return;
  video_->release();
  std::error_code ignored;
  fs::remove(staged_video_, ignored);
}

absl::Status Recorder::Add(const ViewerFrame& frame) {
  IBR_ASSIGN_OR_RETURN(std::string png, EncodeImage(frame.bgr, ImageEncoding::kPng));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(
      options_.out / "frames" / absl::StrFormat("frame-%05d.png", frame.index), png));
  if (!video_->isOpened()) {
    video_->open(staged_video_.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), options_.fps,
                 frame.bgr.size());
    if (!video_->isOpened()) {
      return absl::InternalError("OpenCV cannot write an mp4v video to " + staged_video_.string());
    }
  }
  video_->write(frame.bgr);
  // The method without auto's reason, which may hold commas.
  absl::StrAppendFormat(&csv_, "%d,%.3f,%d,%.3f,%s,%s\n", frame.index, frame.ms, frame.ideal,
                        frame.mean_rank, frame.method.substr(0, frame.method.find(':')),
                        absl::StrJoin(frame.texture, " ", absl::StreamFormatter()));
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
