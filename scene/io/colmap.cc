#include "scene/io/colmap.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <glog/logging.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "common/stats.h"
#include "common/status.h"
#include "scene/io/image_io.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

struct ModelInfo {
  ColmapCameraModel model;
  const char* name;
  size_t num_params;
  bool distorted;
};

constexpr ModelInfo kModels[] = {
    {ColmapCameraModel::kSimplePinhole, "SIMPLE_PINHOLE", 3, false},
    {ColmapCameraModel::kPinhole, "PINHOLE", 4, false},
    {ColmapCameraModel::kSimpleRadial, "SIMPLE_RADIAL", 4, true},
    {ColmapCameraModel::kRadial, "RADIAL", 5, true},
    {ColmapCameraModel::kOpenCv, "OPENCV", 8, true},
};

const ModelInfo& InfoOf(ColmapCameraModel model) {
  for (const ModelInfo& info : kModels) {
    if (info.model == model) return info;
  }
  LOG(FATAL) << "unknown camera model";
}

// The whitespace-separated fields of one line, with where it came from, so that
// every parse error can name the file, line and field.
class Line {
 public:
  Line(std::string file, int number, absl::string_view text)
      : file_(std::move(file)),
        number_(number),
        fields_(absl::StrSplit(text, absl::ByAnyChar(" \t"), absl::SkipEmpty())) {}

  size_t size() const { return fields_.size(); }
  absl::string_view field(size_t i) const { return fields_[i]; }

  absl::Status Error(absl::string_view message) const {
    return absl::InvalidArgumentError(absl::StrCat(file_, ":", number_, ": ", message));
  }
  absl::Status ExpectFields(size_t at_least, absl::string_view layout) const {
    if (fields_.size() >= at_least) return absl::OkStatus();
    return Error(absl::StrFormat("expected at least %d fields (%s), got %d", at_least, layout,
                                 fields_.size()));
  }
  absl::StatusOr<double> Double(size_t i, absl::string_view name) const {
    double value;
    if (!absl::SimpleAtod(fields_[i], &value) || !std::isfinite(value)) {
      return Error(absl::StrFormat("field %d (%s) is not a finite number: '%s'", i + 1, name,
                                   fields_[i]));
    }
    return value;
  }
  absl::StatusOr<int64_t> Int(size_t i, absl::string_view name) const {
    int64_t value;
    if (!absl::SimpleAtoi(fields_[i], &value)) {
      return Error(
          absl::StrFormat("field %d (%s) is not an integer: '%s'", i + 1, name, fields_[i]));
    }
    return value;
  }
  absl::StatusOr<uint32_t> Id(size_t i, absl::string_view name) const {
    IBR_ASSIGN_OR_RETURN(int64_t value, Int(i, name));
    if (value < 0 || value >= static_cast<int64_t>(CameraId::kInvalidValue)) {
      return Error(absl::StrFormat("field %d (%s) is out of range: %d", i + 1, name, value));
    }
    return static_cast<uint32_t>(value);
  }

 private:
  std::string file_;
  int number_;
  std::vector<absl::string_view> fields_;
};

// Reads the lines of a COLMAP text file. `skip_blank` drops empty lines as well
// as comments; images.txt keeps them, since an image's POINTS2D line may be empty.
absl::StatusOr<std::vector<std::pair<int, std::string>>> ReadLines(const fs::path& path,
                                                                    bool skip_blank) {
  IBR_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  std::vector<std::pair<int, std::string>> lines;
  int number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++number;
    line = absl::StripAsciiWhitespace(line);
    if (!line.empty() && line.front() == '#') continue;
    if (line.empty() && skip_blank) continue;
    lines.emplace_back(number, std::string(line));
  }
  while (!lines.empty() && lines.back().second.empty()) lines.pop_back();
  return lines;
}

absl::Status ParseCameras(const fs::path& path, ColmapModel& model) {
  IBR_ASSIGN_OR_RETURN(auto lines, ReadLines(path, /*skip_blank=*/true));
  std::set<CameraId> seen;
  for (const auto& [number, text] : lines) {
    Line line(path.string(), number, text);
    IBR_RETURN_IF_ERROR(line.ExpectFields(4, "CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]"));
    ColmapCamera camera;
    IBR_ASSIGN_OR_RETURN(uint32_t id, line.Id(0, "CAMERA_ID"));
    camera.id = CameraId(id);
    const ModelInfo* info = nullptr;
    for (const ModelInfo& candidate : kModels) {
      if (line.field(1) == candidate.name) info = &candidate;
    }
    if (info == nullptr) {
      return line.Error(absl::StrCat(
          "unknown or unsupported camera model '", line.field(1),
          "' (supported: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV; undistort "
          "others with colmap image_undistorter first)"));
    }
    camera.model = info->model;
    if (line.size() != 4 + info->num_params) {
      return line.Error(absl::StrFormat("%s takes %d parameters, got %d", info->name,
                                        info->num_params, line.size() - 4));
    }
    IBR_ASSIGN_OR_RETURN(int64_t width, line.Int(2, "WIDTH"));
    IBR_ASSIGN_OR_RETURN(int64_t height, line.Int(3, "HEIGHT"));
    if (width <= 0 || height <= 0 || width > (1 << 16) || height > (1 << 16)) {
      return line.Error(absl::StrFormat("image size %dx%d is out of range", width, height));
    }
    camera.width = static_cast<int>(width);
    camera.height = static_cast<int>(height);
    for (size_t i = 4; i < line.size(); ++i) {
      IBR_ASSIGN_OR_RETURN(double value, line.Double(i, "PARAMS"));
      camera.params.push_back(value);
    }
    const bool two_focals = camera.model == ColmapCameraModel::kPinhole ||
                            camera.model == ColmapCameraModel::kOpenCv;
    if (!(camera.params[0] > 0) || (two_focals && !(camera.params[1] > 0))) {
      return line.Error("focal length must be positive");
    }
    if (!seen.insert(camera.id).second) {
      return line.Error(absl::StrCat("duplicate CAMERA_ID ", id));
    }
    model.cameras.push_back(std::move(camera));
  }
  if (model.cameras.empty()) return absl::InvalidArgumentError(path.string() + ": no cameras");
  return absl::OkStatus();
}

absl::Status ParseImages(const fs::path& path, ColmapModel& model) {
  IBR_ASSIGN_OR_RETURN(auto lines, ReadLines(path, /*skip_blank=*/false));
  std::set<ImageId> seen_ids;
  std::set<std::string> seen_names;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].second.empty()) continue;  // blank line between records
    Line line(path.string(), lines[i].first, lines[i].second);
    IBR_RETURN_IF_ERROR(line.ExpectFields(10, "IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME"));
    if (line.size() > 10) {
      return line.Error(absl::StrFormat(
          "expected 10 fields (IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME), got %d "
          "(names with spaces are not supported)",
          line.size()));
    }
    ColmapImage image;
    IBR_ASSIGN_OR_RETURN(uint32_t id, line.Id(0, "IMAGE_ID"));
    image.id = ImageId(id);
    double q[4];
    static constexpr const char* kQNames[] = {"QW", "QX", "QY", "QZ"};
    for (int k = 0; k < 4; ++k) {
      IBR_ASSIGN_OR_RETURN(q[k], line.Double(1 + k, kQNames[k]));
    }
    Eigen::Quaterniond rotation(q[0], q[1], q[2], q[3]);
    // COLMAP writes unit quaternions to 17 digits; anything far from unit norm
    // is a broken file, not rounding.
    if (std::abs(rotation.norm() - 1.0) > 1e-3) {
      return line.Error(absl::StrFormat("quaternion (QW QX QY QZ) has norm %g, expected 1",
                                        rotation.norm()));
    }
    image.cam_from_world.rotation = rotation.normalized();
    static constexpr const char* kTNames[] = {"TX", "TY", "TZ"};
    for (int k = 0; k < 3; ++k) {
      IBR_ASSIGN_OR_RETURN(image.cam_from_world.translation[k], line.Double(5 + k, kTNames[k]));
    }
    IBR_ASSIGN_OR_RETURN(uint32_t camera_id, line.Id(8, "CAMERA_ID"));
    image.camera_id = CameraId(camera_id);
    if (model.FindCamera(image.camera_id) == nullptr) {
      return line.Error(absl::StrCat("CAMERA_ID ", camera_id, " is not in cameras.txt"));
    }
    image.name = std::string(line.field(9));
    if (!seen_ids.insert(image.id).second) {
      return line.Error(absl::StrCat("duplicate IMAGE_ID ", id));
    }
    if (!seen_names.insert(image.name).second) {
      return line.Error(absl::StrCat("duplicate NAME ", image.name));
    }
    // The POINTS2D line follows unconditionally (it may be empty).
    if (i + 1 < lines.size()) {
      ++i;
      Line points(path.string(), lines[i].first, lines[i].second);
      if (points.size() % 3 != 0) {
        return points.Error(absl::StrFormat(
            "POINTS2D line must hold triples (X Y POINT3D_ID), got %d fields", points.size()));
      }
      for (size_t k = 0; k < points.size(); k += 3) {
        ColmapObservation observation;
        IBR_ASSIGN_OR_RETURN(observation.xy.x(), points.Double(k, "X"));
        IBR_ASSIGN_OR_RETURN(observation.xy.y(), points.Double(k + 1, "Y"));
        IBR_ASSIGN_OR_RETURN(observation.point3d_id, points.Int(k + 2, "POINT3D_ID"));
        image.points2d.push_back(observation);
      }
    }
    model.images.push_back(std::move(image));
  }
  if (model.images.empty()) return absl::InvalidArgumentError(path.string() + ": no images");
  std::sort(model.images.begin(), model.images.end(),
            [](const ColmapImage& a, const ColmapImage& b) { return a.id < b.id; });
  return absl::OkStatus();
}

absl::Status ParsePoints3D(const fs::path& path, ColmapModel& model) {
  IBR_ASSIGN_OR_RETURN(auto lines, ReadLines(path, /*skip_blank=*/true));
  for (const auto& [number, text] : lines) {
    Line line(path.string(), number, text);
    IBR_RETURN_IF_ERROR(line.ExpectFields(8, "POINT3D_ID X Y Z R G B ERROR TRACK[]"));
    if ((line.size() - 8) % 2 != 0) {
      return line.Error("TRACK must hold pairs (IMAGE_ID POINT2D_IDX)");
    }
    IBR_ASSIGN_OR_RETURN(int64_t id, line.Int(0, "POINT3D_ID"));
    ColmapPoint3D point;
    static constexpr const char* kNames[] = {"X", "Y", "Z"};
    for (int k = 0; k < 3; ++k) {
      IBR_ASSIGN_OR_RETURN(point.xyz[k], line.Double(1 + k, kNames[k]));
    }
    if (!model.points3d.emplace(id, point).second) {
      return line.Error(absl::StrCat("duplicate POINT3D_ID ", id));
    }
  }
  return absl::OkStatus();
}

std::string FormatDouble(double v) { return absl::StrFormat("%.17g", v); }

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

}  // namespace

const ColmapCamera* ColmapModel::FindCamera(CameraId id) const {
  for (const ColmapCamera& camera : cameras) {
    if (camera.id == id) return &camera;
  }
  return nullptr;
}

absl::StatusOr<ColmapModel> ReadColmapModel(const fs::path& dir) {
  ColmapModel model;
  IBR_RETURN_IF_ERROR(ParseCameras(dir / "cameras.txt", model));
  IBR_RETURN_IF_ERROR(ParseImages(dir / "images.txt", model));
  std::error_code ec;
  if (fs::exists(dir / "points3D.txt", ec)) {
    model.has_points3d = true;
    IBR_RETURN_IF_ERROR(ParsePoints3D(dir / "points3D.txt", model));
  }
  return model;
}

absl::Status WriteColmapModel(const fs::path& dir, const ColmapModel& model) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return absl::PermissionDeniedError(dir.string() + ": cannot create: " + ec.message());
  std::string cameras =
      "# Camera list with one line of data per camera:\n"
      "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n";
  for (const ColmapCamera& camera : model.cameras) {
    absl::StrAppend(&cameras, camera.id.value(), " ", InfoOf(camera.model).name, " ",
                    camera.width, " ", camera.height);
    for (double p : camera.params) absl::StrAppend(&cameras, " ", FormatDouble(p));
    cameras += "\n";
  }
  std::string images =
      "# Image list with two lines of data per image:\n"
      "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  for (const ColmapImage& image : model.images) {
    const Eigen::Quaterniond& q = image.cam_from_world.rotation;
    const Eigen::Vector3d& t = image.cam_from_world.translation;
    absl::StrAppend(&images, image.id.value(), " ", FormatDouble(q.w()), " ",
                    FormatDouble(q.x()), " ", FormatDouble(q.y()), " ", FormatDouble(q.z()), " ",
                    FormatDouble(t.x()), " ", FormatDouble(t.y()), " ", FormatDouble(t.z()), " ",
                    image.camera_id.value(), " ", image.name, "\n");
    for (size_t k = 0; k < image.points2d.size(); ++k) {
      const ColmapObservation& o = image.points2d[k];
      absl::StrAppend(&images, k ? " " : "", FormatDouble(o.xy.x()), " ", FormatDouble(o.xy.y()),
                      " ", o.point3d_id);
    }
    images += "\n";
  }
  std::string points =
      "# 3D point list with one line of data per point:\n"
      "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n";
  for (const auto& [id, point] : model.points3d) {
    absl::StrAppend(&points, id, " ", FormatDouble(point.xyz.x()), " ",
                    FormatDouble(point.xyz.y()), " ", FormatDouble(point.xyz.z()),
                    " 128 128 128 0\n");
  }
  IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / "cameras.txt", cameras));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / "images.txt", images));
  return WriteFileAtomic(dir / "points3D.txt", points);
}

absl::StatusOr<Intrinsics> PinholeIntrinsics(const ColmapCamera& camera) {
  if (InfoOf(camera.model).distorted) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "camera %d has the distorted model %s; only SIMPLE_PINHOLE and PINHOLE are used "
        "as they are (import the model with `ibr scene import-colmap`, which undistorts, "
        "or undistort it with COLMAP first)",
        camera.id.value(), InfoOf(camera.model).name));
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
    model.cameras.push_back({camera.id, ColmapCameraModel::kPinhole, k.width, k.height,
                             {k.fx, k.fy, k.cx, k.cy}});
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

namespace {

// Remaps a distorted image onto its pinhole camera with OpenCV. OpenCV puts
// pixel centres at integer coordinates, so the principal point moves by -0.5.
cv::Mat Undistort(const cv::Mat& distorted, const ColmapCamera& camera) {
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

}  // namespace

absl::StatusOr<ImportColmapSummary> ImportColmap(const ImportColmapOptions& options) {
  if (options.fallback_depth_range) {
    const DepthRange& r = *options.fallback_depth_range;
    if (!(r.near > 0) || !(r.far > r.near) || !std::isfinite(r.far)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "ImportColmapOptions.fallback_depth_range %g,%g: need 0 < near < far, both finite",
          r.near, r.far));
    }
  }
  IBR_ASSIGN_OR_RETURN(ColmapModel model, ReadColmapModel(options.model_dir));
  IBR_ASSIGN_OR_RETURN(StagingDir staging, StagingDir::Create(options.out));
  const fs::path images_out = staging.path() / kImagesDirName;

  SceneManifest manifest;
  manifest.name = options.scene_name.empty()
                      ? fs::absolute(options.out).lexically_normal().filename().string()
                      : options.scene_name;
  for (const ColmapCamera& camera : model.cameras) {
    manifest.cameras.push_back({camera.id, PinholePart(camera)});
  }

  ImportColmapSummary summary;
  for (const ColmapImage& colmap_image : model.images) {
    const ColmapCamera& camera = *model.FindCamera(colmap_image.camera_id);
    ReferenceImage image;
    image.id = colmap_image.id;
    image.name = colmap_image.name;
    image.camera_id = colmap_image.camera_id;
    image.cam_from_world = colmap_image.cam_from_world;
    const std::string label = absl::StrFormat("%s: image %d '%s'",
                                              (options.model_dir / "images.txt").string(),
                                              image.id.value(), image.name);

    // Depth range from the 3D points this image observes.
    std::vector<double> depths;
    for (const ColmapObservation& observation : colmap_image.points2d) {
      auto it = model.points3d.find(observation.point3d_id);
      if (observation.point3d_id == kNoPoint3D || it == model.points3d.end()) continue;
      const double z = (image.cam_from_world * it->second.xyz).z();
      if (z > 0) depths.push_back(z);
    }
    if (!depths.empty()) {
      const double factor = 1.0 + options.depth_margin;
      image.depth_range.near = Quantile(depths, options.depth_percentile) / factor;
      image.depth_range.far = Quantile(depths, 1.0 - options.depth_percentile) * factor;
      ++summary.depth_from_points;
    } else if (options.fallback_depth_range) {
      image.depth_range = *options.fallback_depth_range;
      ++summary.depth_from_fallback;
    } else {
      return absl::InvalidArgumentError(absl::StrCat(
          label,
          model.has_points3d ? " observes no 3D point in front of it"
                             : " has no depth information (the model has no points3D.txt)",
          ", and ImportColmapOptions.fallback_depth_range is not set (the depth range to give "
          "such images, scene units along the optical axis)"));
    }

    const fs::path source = options.images_dir / colmap_image.name;
    absl::StatusOr<std::string> bytes = ReadFile(source);
    if (!bytes.ok()) return Annotate(bytes.status(), label);
    IBR_ASSIGN_OR_RETURN(cv::Mat decoded, DecodeImage(*bytes, source.string()));
    if (decoded.cols != camera.width || decoded.rows != camera.height) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s: %s is %dx%d pixels but camera %d in cameras.txt says %dx%d", label,
          source.string(), decoded.cols, decoded.rows, camera.id.value(), camera.width,
          camera.height));
    }
    const bool is_png = bytes->starts_with("\x89PNG");
    const bool is_jpeg = bytes->starts_with("\xFF\xD8\xFF");
    const bool distorted = InfoOf(camera.model).distorted;
    if (distorted || !(is_png || is_jpeg)) {
      const cv::Mat pixels = distorted ? Undistort(decoded, camera) : decoded;
      IBR_RETURN_IF_ERROR(Annotate(WriteReferenceImage(images_out, pixels, image), label));
      if (distorted) ++summary.undistorted;
    } else {
      // Pinhole: the original bytes, untouched (no re-encoding loss).
      const fs::path destination = images_out / image.name;
      std::error_code ec;
      fs::create_directories(destination.parent_path(), ec);
      IBR_RETURN_IF_ERROR(WriteFileAtomic(destination, *bytes));
      image.byte_size = bytes->size();
      image.sha256 = Sha256Hex(*bytes);
      image.encoding = is_png ? ImageEncoding::kPng : ImageEncoding::kJpeg;
    }
    manifest.images.push_back(std::move(image));
    ++summary.images;
  }
  UpdateSceneDepthRange(manifest);
  IBR_RETURN_IF_ERROR(WriteManifest(staging.path(), manifest));
  IBR_RETURN_IF_ERROR(staging.Commit(options.force));
  return summary;
}

}  // namespace ibr
