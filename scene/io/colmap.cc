#include "scene/io/colmap.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "common/stats.h"
#include "common/status.h"
#include "scene/image_header.h"
#include "scene/io/colmap_binary.h"
#include "scene/io/colmap_text.h"
#include "scene/io/export_sidecar.h"
#include "scene/io/image_io.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

// The pinhole camera of a model: the camera itself for SIMPLE_PINHOLE and
// PINHOLE; for a distorted one, the pinhole camera its images are undistorted
// onto (same focal length(s) and principal point).
Intrinsics PinholePart(const ColmapCamera& camera) {
  const std::vector<double>& p = camera.params;
  if (camera.model == ColmapCameraModel::kPinhole || camera.model == ColmapCameraModel::kOpenCv) {
    return Intrinsics{p[0], p[1], p[2], p[3], camera.width, camera.height};
  }
  return Intrinsics{p[0], p[0], p[1], p[2], camera.width, camera.height};
}

bool IsFile(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

bool IsDirectory(const fs::path& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

}  // namespace

absl::StatusOr<ColmapFormat> DetectColmapFormat(const fs::path& dir) {
  if (IsFile(dir / "cameras.bin") && IsFile(dir / "images.bin")) return ColmapFormat::kBinary;
  if (IsFile(dir / "cameras.txt") && IsFile(dir / "images.txt")) return ColmapFormat::kText;
  return absl::NotFoundError(
      absl::StrCat(dir.string(),
                   ": no COLMAP model (looked for cameras.bin and images.bin, or cameras.txt "
                   "and images.txt)"));
}

absl::StatusOr<ColmapModel> ReadColmapModel(const fs::path& dir) {
  IBR_ASSIGN_OR_RETURN(ColmapFormat format, DetectColmapFormat(dir));
  return format == ColmapFormat::kBinary ? ReadColmapBinary(dir) : ReadColmapText(dir);
}

absl::Status WriteColmapModel(const fs::path& dir, const ColmapModel& model, ColmapFormat format) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return absl::PermissionDeniedError(dir.string() + ": cannot create: " + ec.message());
  return format == ColmapFormat::kBinary ? WriteColmapBinary(dir, model)
                                         : WriteColmapText(dir, model);
}

absl::StatusOr<ColmapWorkspace> FindColmapWorkspace(const fs::path& source) {
  if (!IsDirectory(source)) {
    return absl::NotFoundError(source.string() + ": not a directory");
  }
  ColmapWorkspace workspace;
  std::vector<std::string> looked_at;
  for (const fs::path& candidate :
       {source, source / "sparse" / "0", source / "sparse", source / "0"}) {
    absl::StatusOr<ColmapFormat> format = DetectColmapFormat(candidate);
    looked_at.push_back(candidate.string());
    if (format.ok()) {
      workspace.model_dir = candidate;
      workspace.format = *format;
      break;
    }
  }
  if (workspace.model_dir.empty()) {
    return absl::NotFoundError(absl::StrCat(
        source.string(),
        ": no COLMAP model (cameras.bin and images.bin, or cameras.txt and images.txt) in any "
        "of ",
        absl::StrJoin(looked_at, ", ")));
  }
  // The model folder's ancestors, made absolute so that "." has a parent.
  fs::path model = fs::absolute(workspace.model_dir).lexically_normal();
  if (!model.has_filename()) model = model.parent_path();
  for (const fs::path& candidate : {source / kImagesDirName, model.parent_path() / kImagesDirName,
                                    model.parent_path().parent_path() / kImagesDirName}) {
    if (IsDirectory(candidate)) {
      workspace.images_dir = candidate;
      break;
    }
    workspace.images_looked_at.push_back(candidate);
  }
  return workspace;
}

absl::StatusOr<Intrinsics> PinholeIntrinsics(const ColmapCamera& camera) {
  if (ColmapCameraModelInfoOf(camera.model).distorted) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "camera %d has the distorted model %s; only SIMPLE_PINHOLE and PINHOLE are used "
        "as they are (import the model with `ibr scene import-colmap`, which undistorts, "
        "or undistort it with COLMAP first)",
        camera.id.value(), ColmapCameraModelInfoOf(camera.model).name));
  }
  return PinholePart(camera);
}

absl::StatusOr<std::vector<std::pair<std::string, Camera>>> ColmapPinholeCameras(
    const ColmapModel& model) {
  std::vector<std::pair<std::string, Camera>> cameras;
  for (const ColmapImage& image : model.images) {
    IBR_ASSIGN_OR_RETURN(Intrinsics intrinsics,
                         PinholeIntrinsics(*model.FindCamera(image.camera_id)));
    cameras.emplace_back(image.name, Camera(intrinsics, image.cam_from_world));
  }
  return cameras;
}

ColmapModel ColmapModelFromManifest(const SceneManifest& manifest) {
  ColmapModel model;
  for (const SceneCamera& camera : manifest.cameras) {
    const Intrinsics& k = camera.intrinsics;
    model.cameras.push_back(
        {camera.id, ColmapCameraModel::kPinhole, k.width, k.height, {k.fx, k.fy, k.cx, k.cy}});
  }
  for (const ReferenceImage& image : manifest.images) {
    model.images.push_back({image.id, image.cam_from_world, image.camera_id, image.name, {}});
  }
  return model;
}

Eigen::Vector2d ColmapDistortNormalized(const ColmapCamera& camera, const Eigen::Vector2d& xy) {
  const std::vector<double>& p = camera.params;
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0;
  switch (camera.model) {
    case ColmapCameraModel::kSimplePinhole:
    case ColmapCameraModel::kPinhole:
      return xy;
    case ColmapCameraModel::kSimpleRadial:
      k1 = p[3];
      break;
    case ColmapCameraModel::kRadial:
      k1 = p[3];
      k2 = p[4];
      break;
    case ColmapCameraModel::kOpenCv:
      k1 = p[4];
      k2 = p[5];
      p1 = p[6];
      p2 = p[7];
      break;
  }
  const double u = xy.x(), v = xy.y();
  const double r2 = u * u + v * v;
  const double radial = 1 + k1 * r2 + k2 * r2 * r2;
  return {u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u * u),
          v * radial + 2 * p2 * u * v + p1 * (r2 + 2 * v * v)};
}

// OpenCV puts pixel centres at integer coordinates, so the principal point
// moves by -0.5.
cv::Mat UndistortColmapImage(const cv::Mat& distorted, const ColmapCamera& camera) {
  if (!ColmapCameraModelInfoOf(camera.model).distorted) return distorted;
  const Intrinsics k = PinholePart(camera);
  const std::vector<double>& p = camera.params;
  cv::Mat k_cv = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx - 0.5, 0, k.fy, k.cy - 0.5, 0, 0, 1);
  cv::Mat dist = cv::Mat::zeros(1, 4, CV_64F);
  switch (camera.model) {
    case ColmapCameraModel::kSimpleRadial:
      dist.at<double>(0) = p[3];
      break;
    case ColmapCameraModel::kRadial:
      dist.at<double>(0) = p[3];
      dist.at<double>(1) = p[4];
      break;
    case ColmapCameraModel::kOpenCv:
      for (int i = 0; i < 4; ++i) dist.at<double>(i) = p[4 + i];
      break;
    default:
      LOG(FATAL) << "not a distorted model";
  }
  cv::Mat map_x, map_y;
  cv::initUndistortRectifyMap(k_cv, dist, cv::Mat(), k_cv, distorted.size(), CV_32FC1, map_x,
                              map_y);
  cv::Mat undistorted;
  cv::remap(distorted, undistorted, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return undistorted;
}

namespace {

absl::Status CheckFallbackDepthRange(const std::optional<DepthRange>& fallback) {
  if (!fallback) return absl::OkStatus();
  const DepthRange& r = *fallback;
  if (!(r.near > 0) || !(r.far > r.near) || !std::isfinite(r.far)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "ImportColmapOptions.fallback_depth_range %g,%g: need 0 < near < far, both finite", r.near,
        r.far));
  }
  return absl::OkStatus();
}

// The images folder: the options' or else the one beside the model.
absl::StatusOr<fs::path> ImagesDir(const ImportColmapOptions& options,
                                   const ColmapWorkspace& workspace) {
  if (!options.images_dir.empty()) return options.images_dir;
  if (workspace.images_dir.empty()) {
    std::vector<std::string> looked_at;
    for (const fs::path& path : workspace.images_looked_at) looked_at.push_back(path.string());
    return absl::NotFoundError(absl::StrCat(
        "ImportColmapOptions.images_dir is not set and no images folder was found beside the "
        "model ",
        workspace.model_dir.string(), " (looked for ", absl::StrJoin(looked_at, ", "), ")"));
  }
  return workspace.images_dir;
}

// A NAME is read under the images folder and written under the output: every
// one is checked before anything is read or written, so `../../x` or an
// absolute NAME can neither escape the output nor leave a file behind.
absl::Status CheckImageNames(const ColmapModel& model, const fs::path& images_file) {
  for (const ColmapImage& image : model.images) {
    if (absl::Status s = ValidateImageName(image.name); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrFormat("%s: image %d: NAME '%s': %s",
                                                        images_file.string(), image.id.value(),
                                                        image.name, s.message()));
    }
  }
  return absl::OkStatus();
}

// The standard split of COLMAP scenes (Mip-NeRF 360's and 3DGS's `llffhold`):
// every 8th image in name order, from the first, is held out.
std::set<std::string> HeldOutNames(const ColmapModel& model, DatasetSplit split) {
  std::set<std::string> held_out;
  if (split != DatasetSplit::kStandard) return held_out;
  std::vector<std::string> names;
  for (const ColmapImage& image : model.images) names.push_back(image.name);
  std::sort(names.begin(), names.end());
  for (size_t i = 0; i < names.size(); i += 8) held_out.insert(names[i]);
  return held_out;
}

// The depth range of `image` from the 3D points it observes in front of it;
// none when it observes none.
std::optional<DepthRange> DepthRangeFromPoints(const ColmapImage& image, const ColmapModel& model,
                                               const ImportColmapOptions& options) {
  std::vector<double> depths;
  for (const ColmapObservation& observation : image.points2d) {
    auto it = model.points3d.find(observation.point3d_id);
    if (observation.point3d_id == kNoPoint3D || it == model.points3d.end()) continue;
    const double z = (image.cam_from_world * it->second.xyz).z();
    if (z > 0) depths.push_back(z);
  }
  if (depths.empty()) return std::nullopt;
  const double factor = 1.0 + options.depth_margin;
  return DepthRange{Quantile(depths, options.depth_percentile) / factor,
                    Quantile(depths, 1.0 - options.depth_percentile) * factor};
}

// The image file of a view of `camera`, checked against it and decoded: its
// bytes as they are for a pinhole camera, else undistorted onto its pinhole
// camera and encoded as its name says. Errors begin with `label`.
absl::StatusOr<std::string> LoadColmapImage(const fs::path& source, const std::string& name,
                                            const ColmapCamera& camera,
                                            const std::string& cameras_file,
                                            const std::string& label) {
  absl::StatusOr<std::string> bytes = ReadFile(source);
  if (!bytes.ok()) return Annotate(bytes.status(), label);
  // The size from the header, against the camera, before any decode.
  absl::StatusOr<ImageHeader> header = ReadImageHeader(*bytes);
  if (!header.ok()) return Annotate(header.status(), absl::StrCat(label, ": ", source.string()));
  if (header->width != camera.width || header->height != camera.height) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %s is %dx%d pixels but camera %d in %s says %dx%d", label,
                        source.string(), header->width, header->height, camera.id.value(),
                        cameras_file, camera.width, camera.height));
  }
  IBR_ASSIGN_OR_RETURN(cv::Mat decoded, DecodeImage(*bytes, source.string()));
  if (!ColmapCameraModelInfoOf(camera.model).distorted) return bytes;  // no re-encoding loss
  absl::StatusOr<std::string> encoded =
      EncodeImage(UndistortColmapImage(decoded, camera), EncodingFromName(name));
  if (!encoded.ok()) return Annotate(encoded.status(), label);
  return encoded;
}

}  // namespace

absl::StatusOr<ImportColmapSummary> ImportColmap(const ImportColmapOptions& options) {
  IBR_RETURN_IF_ERROR(CheckFallbackDepthRange(options.fallback_depth_range));
  IBR_ASSIGN_OR_RETURN(ColmapWorkspace workspace, FindColmapWorkspace(options.model_dir));
  ImportColmapSummary summary;
  IBR_ASSIGN_OR_RETURN(summary.images_dir, ImagesDir(options, workspace));
  summary.model_dir = workspace.model_dir;
  IBR_ASSIGN_OR_RETURN(const ColmapModel model, ReadColmapModel(workspace.model_dir));
  summary.format = model.format;
  const std::string images_file = (workspace.model_dir / model.FileName("images")).string();
  IBR_RETURN_IF_ERROR(CheckImageNames(model, images_file));

  DatasetSceneOptions scene{options.out, options.scene_name, options.force};
  scene.dataset_root = options.model_dir;
  // An ibr export's sidecar gives every image its depth range.
  const bool sidecar = HasExportSidecar(options.model_dir);
  for (const ColmapCamera& camera : model.cameras) {
    scene.cameras.push_back({camera.id, PinholePart(camera)});
  }
  const std::set<std::string> held_out = HeldOutNames(model, options.split);
  std::vector<DatasetView> views;
  for (const ColmapImage& image : model.images) {
    const ColmapCamera& camera = *model.FindCamera(image.camera_id);
    DatasetView view;
    view.name = image.name;
    view.source = summary.images_dir / image.name;
    IBR_RETURN_IF_ERROR(CheckInsideDataset(view.source, summary.images_dir));
    view.label = absl::StrFormat("%s: image %d '%s'", images_file, image.id.value(), image.name);
    view.id = image.id;
    view.camera_id = camera.id;
    view.intrinsics = PinholePart(camera);
    view.cam_from_world = image.cam_from_world;
    view.target = held_out.contains(image.name);
    if (std::optional<DepthRange> range = DepthRangeFromPoints(image, model, options)) {
      view.depth_range = *range;
      ++summary.depth_from_points;
    } else if (options.fallback_depth_range) {
      view.depth_range = *options.fallback_depth_range;
      ++summary.depth_from_fallback;
    } else {
      const absl::Status missing = absl::InvalidArgumentError(absl::StrCat(
          view.label,
          model.has_points3d ? " observes no 3D point in front of it"
                             : absl::StrCat(" has no depth information (the model has no ",
                                            model.FileName("points3D"), ")"),
          ", and ImportColmapOptions.fallback_depth_range is not set (the depth range to give "
          "such images, scene units along the optical axis)"));
      if (!sidecar) return missing;
      view.depth_range = DepthRange{1, 2};  // the sidecar's, once applied
      view.missing_depth_range = std::string(missing.message());
    }
    view.load = [source = view.source, name = view.name, &camera,
                 cameras_file = model.FileName("cameras"), label = view.label] {
      return LoadColmapImage(source, name, camera, cameras_file, label);
    };
    if (ColmapCameraModelInfoOf(camera.model).distorted) ++summary.undistorted;
    views.push_back(std::move(view));
  }
  if (held_out.size() == model.images.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: all %d images are held out: a scene needs at least one reference",
                        workspace.model_dir.string(), held_out.size()));
  }
  IBR_ASSIGN_OR_RETURN(const DatasetSceneSummary written, WriteDatasetScene(views, scene));
  summary.images = written.references;
  summary.targets = written.targets;
  summary.restored = written.restored;
  return summary;
}

}  // namespace ibr
