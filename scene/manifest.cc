#include "scene/manifest.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>

#include <glog/logging.h>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/status.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

constexpr double kUnitQuaternionTolerance = 1e-6;

bool AllFinite(std::initializer_list<double> values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

absl::Status ValidateDepthRange(const DepthRange& range, absl::string_view field) {
  if (!AllFinite({range.near, range.far}) || !(range.near > 0) || !(range.far > range.near)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: near %g, far %g: need 0 < near < far, both finite", field, range.near, range.far));
  }
  return absl::OkStatus();
}

}  // namespace

bool IsSha256Hex(absl::string_view s) {
  return s.size() == 64 && s.find_first_not_of("0123456789abcdef") == absl::string_view::npos;
}

std::string DepthMapName(ImageId id) { return absl::StrCat(id.value(), ".png"); }

std::string MaskName(ImageId id) { return absl::StrCat(id.value(), ".png"); }

std::string ManifestImageLabel(size_t index, const ReferenceImage& image) {
  return absl::StrFormat("images[%d] (id %d, '%s')", index, image.id.value(), image.name);
}

absl::Status ValidateImageName(const std::string& name) {
  if (name.empty()) return absl::InvalidArgumentError("name is empty");
  if (name.front() == '/' || absl::StrContains(name, '\\') ||
      name.find('\0') != std::string::npos) {
    return absl::InvalidArgumentError("name must be a relative path with '/' separators");
  }
  if (name.back() == '/')
    return absl::InvalidArgumentError("name must name a file, not end in '/'");
  for (char c : name) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
      return absl::InvalidArgumentError("name must not contain control characters");
    }
  }
  for (const auto& part : fs::path(name)) {
    if (part == ".." || part == ".") {
      return absl::InvalidArgumentError("name must not contain '.' or '..' components");
    }
  }
  return absl::OkStatus();
}

ImageEncoding EncodingFromName(absl::string_view name) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return absl::EndsWith(lower, ".jpg") || absl::EndsWith(lower, ".jpeg") ? ImageEncoding::kJpeg
                                                                         : ImageEncoding::kPng;
}

const SceneCamera* SceneManifest::FindCamera(CameraId id) const {
  for (const SceneCamera& camera : cameras) {
    if (camera.id == id) return &camera;
  }
  return nullptr;
}

const ReferenceImage* SceneManifest::FindImage(ImageId id) const {
  auto it = std::lower_bound(images.begin(), images.end(), id,
                             [](const ReferenceImage& image, ImageId v) { return image.id < v; });
  return it != images.end() && it->id == id ? &*it : nullptr;
}

absl::StatusOr<size_t> FindImageByUserName(const SceneManifest& manifest, absl::string_view name) {
  for (const bool whole : {true, false}) {
    for (size_t i = 0; i < manifest.images.size(); ++i) {
      const std::string& image = manifest.images[i].name;
      if (whole ? image == name : fs::path(image).replace_extension().string() == name) return i;
    }
  }
  size_t index = 0;
  if (!name.empty() && std::all_of(name.begin(), name.end(), absl::ascii_isdigit) &&
      absl::SimpleAtoi(name, &index) && index < manifest.images.size()) {
    return index;
  }
  return absl::NotFoundError(absl::StrFormat(
      "'%s' is no image of scene '%s': give an image's file name (e.g. '%s'), that name "
      "without its extension, or a 0-based index below %d",
      name, manifest.name, manifest.images.empty() ? "" : manifest.images.front().name,
      manifest.images.size()));
}

Camera SceneManifest::CameraOf(const ReferenceImage& image) const {
  const SceneCamera* camera = FindCamera(image.camera_id);
  CHECK(camera != nullptr) << "image " << image.id << " refers to unknown camera "
                           << image.camera_id << " (manifest not validated?)";
  return Camera(camera->intrinsics, image.cam_from_world);
}

absl::Status ValidateManifest(const SceneManifest& manifest) {
  if (manifest.cameras.empty()) return absl::InvalidArgumentError("cameras: none listed");
  if (manifest.images.empty()) return absl::InvalidArgumentError("images: none listed");
  std::set<CameraId> camera_ids;
  for (size_t i = 0; i < manifest.cameras.size(); ++i) {
    const SceneCamera& camera = manifest.cameras[i];
    const Intrinsics& k = camera.intrinsics;
    std::string field = absl::StrFormat("cameras[%d] (id %d).intrinsics", i, camera.id.value());
    if (!camera.id.IsValid()) {
      return absl::InvalidArgumentError(absl::StrFormat("cameras[%d].id: reserved value", i));
    }
    if (!camera_ids.insert(camera.id).second) {
      return absl::InvalidArgumentError(
          absl::StrFormat("cameras[%d].id: duplicate id %d", i, camera.id.value()));
    }
    if (!AllFinite({k.fx, k.fy}) || !(k.fx > 0) || !(k.fy > 0)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s.fx/fy: focal length must be positive and finite, got fx=%g fy=%g",
                          field, k.fx, k.fy));
    }
    if (!AllFinite({k.cx, k.cy})) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".cx/cy: not finite"));
    }
    if (k.width <= 0 || k.height <= 0) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s.width/height: must be positive, got %dx%d", field, k.width, k.height));
    }
    if (int64_t{k.width} * k.height > kMaxImagePixels) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s.width/height: %dx%d pixels, more than the %d that ibr reads", field,
                          k.width, k.height, kMaxImagePixels));
    }
  }
  std::set<std::string> names;
  for (size_t i = 0; i < manifest.images.size(); ++i) {
    const ReferenceImage& image = manifest.images[i];
    const std::string label = ManifestImageLabel(i, image);
    if (!image.id.IsValid()) {
      return absl::InvalidArgumentError(absl::StrCat(label, ".id: reserved value"));
    }
    if (i > 0 && !(manifest.images[i - 1].id < image.id)) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, ".id: ids must be unique and ascending (previous is ",
                       manifest.images[i - 1].id.value(), ")"));
    }
    if (absl::Status s = ValidateImageName(image.name); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(label, ".name: ", s.message()));
    }
    if (!names.insert(image.name).second) {
      return absl::InvalidArgumentError(absl::StrCat(label, ".name: duplicate name"));
    }
    if (!camera_ids.contains(image.camera_id)) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, ".camera_id: no camera with id ", image.camera_id.value()));
    }
    const Eigen::Quaterniond& q = image.cam_from_world.rotation;
    const Eigen::Vector3d& t = image.cam_from_world.translation;
    if (!AllFinite({q.w(), q.x(), q.y(), q.z()})) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, ".pose.qw/qx/qy/qz: quaternion is not finite"));
    }
    if (std::abs(q.norm() - 1.0) > kUnitQuaternionTolerance) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s.pose.qw/qx/qy/qz: quaternion norm is %.9g, must be 1 (to %g)", label,
                          q.norm(), kUnitQuaternionTolerance));
    }
    if (!AllFinite({t.x(), t.y(), t.z()})) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, ".pose.tx/ty/tz: translation is not finite"));
    }
    IBR_RETURN_IF_ERROR(ValidateDepthRange(image.depth_range, label + ".depth_range"));
    if (!IsSha256Hex(image.sha256)) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, ".sha256: must be 64 lower-case hex characters"));
    }
    if (image.byte_size == 0) {
      return absl::InvalidArgumentError(absl::StrCat(label, ".byte_size: must be positive"));
    }
    if (image.depth.has_value()) {
      if (!IsSha256Hex(image.depth->sha256)) {
        return absl::InvalidArgumentError(
            absl::StrCat(label, ".depth.sha256: must be 64 lower-case hex characters"));
      }
      if (!IsSha256Hex(image.depth->inputs_sha256)) {
        return absl::InvalidArgumentError(
            absl::StrCat(label, ".depth.inputs_sha256: must be 64 lower-case hex characters"));
      }
      if (image.depth->byte_size == 0) {
        return absl::InvalidArgumentError(
            absl::StrCat(label, ".depth.byte_size: must be positive"));
      }
    }
    if (image.mask.has_value()) {
      if (!IsSha256Hex(image.mask->sha256)) {
        return absl::InvalidArgumentError(
            absl::StrCat(label, ".mask.sha256: must be 64 lower-case hex characters"));
      }
      if (image.mask->byte_size == 0) {
        return absl::InvalidArgumentError(absl::StrCat(label, ".mask.byte_size: must be positive"));
      }
    }
  }
  return ValidateDepthRange(manifest.depth_range, "depth_range");
}

void UpdateSceneDepthRange(SceneManifest& manifest) {
  DepthRange range{std::numeric_limits<double>::infinity(), 0.0};
  for (const ReferenceImage& image : manifest.images) {
    range.near = std::min(range.near, image.depth_range.near);
    range.far = std::max(range.far, image.depth_range.far);
  }
  manifest.depth_range = range;
}

}  // namespace ibr
