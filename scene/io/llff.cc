#include "scene/io/llff.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <system_error>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/image_header.h"
#include "scene/io/npy.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

constexpr char kPosesFile[] = "poses_bounds.npy";

// Element (r, c) of a row's 3x5 matrix.
double At(const double* row, int r, int c) { return row[5 * r + c]; }

bool IsImageFile(const fs::path& path) {
  const std::string ext = absl::AsciiStrToLower(path.extension().string());
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png";
}

}  // namespace

std::array<double, kLlffColumns> LlffRowFromCamera(const Camera& camera, const DepthRange& bounds) {
  const Eigen::Matrix3d world_from_cam =
      camera.cam_from_world().rotation.toRotationMatrix().transpose();
  Eigen::Matrix<double, 3, 5> m;
  m.col(0) = world_from_cam.col(1);   // down
  m.col(1) = world_from_cam.col(0);   // right
  m.col(2) = -world_from_cam.col(2);  // backwards
  m.col(3) = camera.Center();
  const Intrinsics& k = camera.intrinsics();
  m.col(4) = Eigen::Vector3d(k.height, k.width, k.fx);
  std::array<double, kLlffColumns> row;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 5; ++c) row[5 * r + c] = m(r, c);
  }
  row[15] = bounds.near;
  row[16] = bounds.far;
  return row;
}

absl::StatusOr<LlffView> LlffViewFromRow(const double* row, int width, int height) {
  for (size_t i = 0; i < kLlffColumns; ++i) {
    if (!std::isfinite(row[i])) {
      return absl::InvalidArgumentError(absl::StrFormat("column %d is not finite", i));
    }
  }
  const double h = At(row, 0, 4), w = At(row, 1, 4), f = At(row, 2, 4);
  if (!(h > 0) || !(w > 0) || !(f > 0)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "hwf (columns 4, 9, 14) is %g, %g, %g: height, width and focal length must be positive", h,
        w, f));
  }
  const double sx = width / w, sy = height / h;
  if (std::abs(sx / sy - 1) > 0.01) {
    return absl::InvalidArgumentError(
        absl::StrFormat("hwf says %gx%g pixels, the image is %dx%d: not the same aspect ratio", w,
                        h, width, height));
  }
  Eigen::Matrix3d llff;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) llff(r, c) = At(row, r, c);
  }
  Eigen::Matrix3d world_from_cam;
  world_from_cam.col(0) = llff.col(1);
  world_from_cam.col(1) = llff.col(0);
  world_from_cam.col(2) = -llff.col(2);
  const double error = (world_from_cam.transpose() * world_from_cam - Eigen::Matrix3d::Identity())
                           .cwiseAbs()
                           .maxCoeff();
  if (error > 1e-4 || world_from_cam.determinant() < 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "the rotation (columns 0-2, 5-7, 10-12) is not a rotation (R^T R - I up to %g, det %g)",
        error, llff.determinant()));
  }
  const DepthRange bounds{row[15], row[16]};
  if (!(bounds.near > 0) || !(bounds.far > bounds.near)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "bounds (columns 15, 16) are %g, %g: need 0 < near < far", bounds.near, bounds.far));
  }
  Rigid3d cam_from_world;
  cam_from_world.rotation = Eigen::Quaterniond(world_from_cam.transpose()).normalized();
  const Eigen::Vector3d centre(At(row, 0, 3), At(row, 1, 3), At(row, 2, 3));
  cam_from_world.translation = -(cam_from_world.rotation * centre);
  const Intrinsics k{f * sx, f * sy, width / 2.0, height / 2.0, width, height};
  return LlffView{Camera(k, cam_from_world), bounds};
}

absl::StatusOr<ImportLlffSummary> ImportLlff(const ImportLlffOptions& options) {
  const fs::path poses_path = options.source / kPosesFile;
  IBR_ASSIGN_OR_RETURN(NpyMatrix poses, ReadNpyMatrix(poses_path, kLlffColumns));
  ImportLlffSummary summary;
  std::error_code ec;
  if (options.images_dir.empty()) {
    // The standard protocol (NeRF's, LLFF's) scores at an eighth of the
    // capture's size: images_8 first where it splits so.
    const bool standard = options.split == DatasetSplit::kStandard;
    static constexpr std::array<const char*, 3> kFullFirst = {"images", "images_4", "images_8"};
    static constexpr std::array<const char*, 3> kEighthFirst = {"images_8", "images", "images_4"};
    for (const char* name : standard ? kEighthFirst : kFullFirst) {
      if (fs::is_directory(options.source / name, ec)) {
        summary.images_dir = options.source / name;
        break;
      }
    }
    if (summary.images_dir.empty()) {
      return absl::NotFoundError(
          absl::StrCat(options.source.string(),
                       ": no images folder (looked for images, images_4, images_8; "
                       "ImportLlffOptions.images_dir names another)"));
    }
  } else {
    summary.images_dir = options.images_dir;
  }
  std::vector<fs::path> files;
  for (const fs::directory_entry& entry : fs::directory_iterator(summary.images_dir, ec)) {
    if (entry.is_regular_file(ec) && IsImageFile(entry.path())) files.push_back(entry.path());
  }
  if (ec) return absl::NotFoundError(summary.images_dir.string() + ": " + ec.message());
  std::sort(files.begin(), files.end());
  if (files.size() != poses.rows) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s has %d rows but %s holds %d images (.jpg, .jpeg, .png): each row is the pose of "
        "the image of its rank in name order",
        poses_path.string(), poses.rows, summary.images_dir.string(), files.size()));
  }
  std::vector<DatasetView> views;
  for (size_t i = 0; i < files.size(); ++i) {
    DatasetView view;
    view.name = files[i].filename().string();
    view.source = files[i];
    view.label = absl::StrFormat("%s: row %d (%s)", poses_path.string(), i, view.name);
    IBR_RETURN_IF_ERROR(CheckInsideDataset(files[i], options.source));
    absl::StatusOr<std::string> bytes = ReadFile(files[i]);
    if (!bytes.ok()) return Annotate(bytes.status(), view.label);
    absl::StatusOr<ImageHeader> header = ReadImageHeader(*bytes);
    if (!header.ok()) return Annotate(header.status(), view.label);
    absl::StatusOr<LlffView> llff =
        LlffViewFromRow(&poses.values[i * kLlffColumns], header->width, header->height);
    if (!llff.ok()) return Annotate(llff.status(), view.label);
    if (i == 0) summary.scale = header->width / At(&poses.values[0], 1, 4);
    view.intrinsics = llff->camera.intrinsics();
    view.cam_from_world = llff->camera.cam_from_world();
    view.depth_range = options.depth_range.value_or(llff->bounds);
    view.target = options.split == DatasetSplit::kStandard && i % 8 == 0;
    views.push_back(std::move(view));
  }
  DatasetSceneOptions scene{options.out, options.scene_name, options.force};
  scene.dataset_root = options.source;
  return WriteDatasetScene(views, scene, std::move(summary));
}

}  // namespace ibr
