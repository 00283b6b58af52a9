#include "scene/io/colmap_model.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/status.h"

namespace ibr {
namespace {

// In COLMAP's model_id order.
constexpr ColmapCameraModelInfo kModels[] = {
    {ColmapCameraModel::kSimplePinhole, "SIMPLE_PINHOLE", 0, 3, false},
    {ColmapCameraModel::kPinhole, "PINHOLE", 1, 4, false},
    {ColmapCameraModel::kSimpleRadial, "SIMPLE_RADIAL", 2, 4, true},
    {ColmapCameraModel::kRadial, "RADIAL", 3, 5, true},
    {ColmapCameraModel::kOpenCv, "OPENCV", 4, 8, true},
};

}  // namespace

const ColmapCamera* ColmapModel::FindCamera(CameraId id) const {
  for (const ColmapCamera& camera : cameras) {
    if (camera.id == id) return &camera;
  }
  return nullptr;
}

std::string ColmapModel::FileName(absl::string_view stem) const {
  return absl::StrCat(stem, format == ColmapFormat::kBinary ? ".bin" : ".txt");
}

const ColmapCameraModelInfo& ColmapCameraModelInfoOf(ColmapCameraModel model) {
  for (const ColmapCameraModelInfo& info : kModels) {
    if (info.model == model) return info;
  }
  LOG(FATAL) << "unknown camera model";
}

const ColmapCameraModelInfo* FindColmapCameraModel(absl::string_view name) {
  for (const ColmapCameraModelInfo& info : kModels) {
    if (name == info.name) return &info;
  }
  return nullptr;
}

const ColmapCameraModelInfo* FindColmapCameraModel(int32_t id) {
  for (const ColmapCameraModelInfo& info : kModels) {
    if (info.id == id) return &info;
  }
  return nullptr;
}

absl::StatusOr<ColmapModel> ReadColmapFiles(const std::filesystem::path& dir,
                                            const ColmapParsers& parsers) {
  ColmapModel model;
  model.format = parsers.format;
  IBR_RETURN_IF_ERROR(parsers.cameras(dir / model.FileName("cameras"), model));
  IBR_RETURN_IF_ERROR(parsers.images(dir / model.FileName("images"), model));
  const std::filesystem::path points = dir / model.FileName("points3D");
  std::error_code ec;
  if (std::filesystem::is_regular_file(points, ec)) {
    model.has_points3d = true;
    IBR_RETURN_IF_ERROR(parsers.points3d(points, model));
  }
  return model;
}

absl::Status CheckColmapImageSize(int64_t width, int64_t height) {
  if (width <= 0 || height <= 0 || width > (1 << 16) || height > (1 << 16)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("image size %dx%d is out of range", width, height));
  }
  return absl::OkStatus();
}

absl::Status AddColmapCamera(ColmapCamera camera, ColmapModel& model) {
  const bool two_focals =
      camera.model == ColmapCameraModel::kPinhole || camera.model == ColmapCameraModel::kOpenCv;
  if (!(camera.params[0] > 0) || (two_focals && !(camera.params[1] > 0))) {
    return absl::InvalidArgumentError("focal length must be positive");
  }
  if (model.FindCamera(camera.id) != nullptr) {
    return absl::InvalidArgumentError(absl::StrCat("duplicate CAMERA_ID ", camera.id.value()));
  }
  model.cameras.push_back(std::move(camera));
  return absl::OkStatus();
}

absl::Status CheckColmapImage(ColmapImage& image, const ColmapModel& model,
                              std::set<ImageId>& seen_ids, std::set<std::string>& seen_names) {
  // COLMAP writes unit quaternions (to 17 digits in text); anything far from
  // unit norm is a broken file, not rounding.
  const double norm = image.cam_from_world.rotation.norm();
  if (std::abs(norm - 1.0) > 1e-3) {
    return absl::InvalidArgumentError(
        absl::StrFormat("quaternion (QW QX QY QZ) has norm %g, expected 1", norm));
  }
  image.cam_from_world.rotation.normalize();
  if (model.FindCamera(image.camera_id) == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat("CAMERA_ID ", image.camera_id.value(),
                                                   " is not in ", model.FileName("cameras")));
  }
  if (image.name.empty()) return absl::InvalidArgumentError("NAME is empty");
  if (!seen_ids.insert(image.id).second) {
    return absl::InvalidArgumentError(absl::StrCat("duplicate IMAGE_ID ", image.id.value()));
  }
  if (!seen_names.insert(image.name).second) {
    return absl::InvalidArgumentError(absl::StrCat("duplicate NAME ", image.name));
  }
  return absl::OkStatus();
}

void SortColmapImages(ColmapModel& model) {
  std::sort(model.images.begin(), model.images.end(),
            [](const ColmapImage& a, const ColmapImage& b) { return a.id < b.id; });
}

}  // namespace ibr
