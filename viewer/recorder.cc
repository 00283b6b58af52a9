#include "viewer/recorder.h"

#include <system_error>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/strip.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/io/camera_path.h"
#include "scene/io/image_io.h"

namespace ibr {

namespace fs = std::filesystem;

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
      video_(options_.out / options_.video, options_.fps, options_.codecs),
      csv_("frame,ms,ideal,ideal_set,filled,mean_rank,method,texture,reason\n") {}

Recorder::Recorder(Recorder&& other) noexcept = default;

absl::Status Recorder::Add(const ViewerFrame& frame) {
  IBR_RETURN_IF_ERROR(video_.Add(frame.bgr));
  if (!options_.frames_dir.empty()) {
    IBR_ASSIGN_OR_RETURN(std::string png,
                         EncodeImage(frame.bgr, ImageEncoding::kPng, PngEffort::kFast));
    IBR_RETURN_IF_ERROR(
        WriteFileAtomic(options_.frames_dir / absl::StrFormat("frame-%05d.png", frame.index), png));
  }
  // The method, then its reason (auto's choice, or why a frame is black) as
  // a quoted field: it may hold commas.
  const size_t colon = frame.method.find(':');
  std::string reason;
  if (colon != std::string::npos) {
    reason = absl::StrCat(
        "\"",
        absl::StrReplaceAll(absl::StripLeadingAsciiWhitespace(frame.method.substr(colon + 1)),
                            {{"\"", "\"\""}}),
        "\"");
  }
  absl::StrAppendFormat(&csv_, "%d,%.3f,%d,%d,%.4f,%.3f,%s,%s,%s\n", frame.index, frame.ms,
                        frame.ideal, frame.ideal_set, frame.filled, frame.mean_rank,
                        frame.method.substr(0, colon), absl::StrJoin(frame.texture, " "), reason);
  poses_.push_back(frame.cam_from_world);
  return absl::OkStatus();
}

absl::Status Recorder::Finish(const ViewerSummary& summary) {
  IBR_RETURN_IF_ERROR(video_.Finish());
  IBR_RETURN_IF_ERROR(WriteFileAtomic(options_.out / "frames.csv", csv_));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(options_.out / "summary.json", summary.ToJson()));
  if (!options_.camera_path.empty()) {
    IBR_RETURN_IF_ERROR(WriteCameraPath(options_.camera_path, poses_));
  }
  return absl::OkStatus();
}

}  // namespace ibr
