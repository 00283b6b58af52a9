#include "scene/io/nerf.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <system_error>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/io/colmap.h"
#include "scene/io/image_io.h"
#include "scene/io/mask_io.h"

namespace ibr {
namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {

const Eigen::Matrix3d kFlipYZ = Eigen::Vector3d(1, -1, -1).asDiagonal();

// A number under `key` of the frame, else of the file, else nullopt.
absl::StatusOr<std::optional<double>> Number(const Json& frame, const Json& file, const char* key) {
  for (const Json* object : {&frame, &file}) {
    auto it = object->find(key);
    if (it == object->end()) continue;
    if (!it->is_number() || !std::isfinite(it->get<double>())) {
      return absl::InvalidArgumentError(absl::StrCat(key, " is not a finite number"));
    }
    return std::optional<double>(it->get<double>());
  }
  return std::optional<double>();
}

// The image of a frame: `file_path` as it is, else with .png, .jpg, .jpeg.
absl::StatusOr<fs::path> FindImage(const fs::path& dir, const std::string& file_path) {
  std::error_code ec;
  const fs::path base = (dir / file_path).lexically_normal();
  if (fs::is_regular_file(base, ec)) return base;
  for (const char* ext : {".png", ".jpg", ".jpeg", ".PNG", ".JPG"}) {
    fs::path candidate = base;
    candidate += ext;
    if (fs::is_regular_file(candidate, ec)) return candidate;
  }
  return absl::NotFoundError(absl::StrCat("file_path '", file_path, "': no image ", base.string(),
                                          " (nor with .png, .jpg, .jpeg)"));
}

struct Frame {
  DatasetView view;
  bool rgba = false;
  bool undistorted = false;
};

// A frame's transform_matrix: camera-to-world, 4x4 or 3x4 rows of finite numbers, rigid.
absl::StatusOr<Eigen::Matrix4d> ReadTransformMatrix(const Json& frame) {
  auto matrix_it = frame.find("transform_matrix");
  if (matrix_it == frame.end()) return absl::InvalidArgumentError("no transform_matrix");
  Eigen::Matrix4d m;
  if (!matrix_it->is_array() || matrix_it->size() < 3) {
    return absl::InvalidArgumentError("transform_matrix is not a 4x4 (or 3x4) array of rows");
  }
  m.setIdentity();
  for (size_t r = 0; r < matrix_it->size() && r < 4; ++r) {
    const Json& row = (*matrix_it)[r];
    if (!row.is_array() || row.size() != 4) {
      return absl::InvalidArgumentError(
          absl::StrFormat("transform_matrix row %d is not 4 numbers", r));
    }
    for (size_t c = 0; c < 4; ++c) {
      if (!row[c].is_number() || !std::isfinite(row[c].get<double>())) {
        return absl::InvalidArgumentError(
            absl::StrFormat("transform_matrix[%d][%d] is not a finite number", r, c));
      }
      m(r, c) = row[c].get<double>();
    }
  }
  const Eigen::Matrix3d world_from_cam = m.topLeftCorner<3, 3>() * kFlipYZ;
  const double error = (world_from_cam.transpose() * world_from_cam - Eigen::Matrix3d::Identity())
                           .cwiseAbs()
                           .maxCoeff();
  if (error > 1e-4 || world_from_cam.determinant() < 0 ||
      (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "transform_matrix is not rigid (R^T R - I up to %g, det %g, last row %g %g %g %g)", error,
        m.topLeftCorner<3, 3>().determinant(), m(3, 0), m(3, 1), m(3, 2), m(3, 3)));
  }
  return m;
}

// OPENCV's k1, k2, p1, p2.
using Distortion = std::array<double, 4>;

// A frame's k1 k2 p1 p2 (0 where absent), undistorted as the COLMAP import does; a
// fisheye or higher-order term (k3, k4) other than 0 is refused.
absl::StatusOr<Distortion> ReadDistortion(const Json& frame, const Json& file) {
  Distortion distortion = {0, 0, 0, 0};
  static constexpr const char* kDistortion[] = {"k1", "k2", "p1", "p2"};
  for (int k = 0; k < 4; ++k) {
    IBR_ASSIGN_OR_RETURN(std::optional<double> value, Number(frame, file, kDistortion[k]));
    distortion[k] = value.value_or(0);
  }
  for (const char* key : {"k3", "k4"}) {
    IBR_ASSIGN_OR_RETURN(std::optional<double> k, Number(frame, file, key));
    if (k && *k != 0) {
      return absl::UnimplementedError(
          absl::StrCat(key, " is ", *k,
                       ": only k1 k2 p1 p2 distortion is undistorted (undistort the "
                       "capture first, e.g. with COLMAP's image_undistorter)"));
    }
  }
  return distortion;
}

// The pinhole intrinsics of a `width` x `height` image: fl_x (or camera_angle_x), fl_y,
// cx, cy, checked against w and h where given; `image` names the file in errors.
absl::StatusOr<Intrinsics> ReadIntrinsics(const Json& frame, const Json& file, int width,
                                          int height, const std::string& image) {
  IBR_ASSIGN_OR_RETURN(std::optional<double> w, Number(frame, file, "w"));
  IBR_ASSIGN_OR_RETURN(std::optional<double> h, Number(frame, file, "h"));
  if ((w && *w != width) || (h && *h != height)) {
    return absl::InvalidArgumentError(absl::StrFormat("%s is %dx%d pixels but w, h say %gx%g",
                                                      image, width, height, w.value_or(width),
                                                      h.value_or(height)));
  }
  IBR_ASSIGN_OR_RETURN(std::optional<double> fl_x, Number(frame, file, "fl_x"));
  IBR_ASSIGN_OR_RETURN(std::optional<double> fl_y, Number(frame, file, "fl_y"));
  IBR_ASSIGN_OR_RETURN(std::optional<double> angle_x, Number(frame, file, "camera_angle_x"));
  IBR_ASSIGN_OR_RETURN(std::optional<double> cx, Number(frame, file, "cx"));
  IBR_ASSIGN_OR_RETURN(std::optional<double> cy, Number(frame, file, "cy"));
  double fx;
  if (fl_x) {
    fx = *fl_x;
  } else if (angle_x && *angle_x > 0 && *angle_x < M_PI) {
    fx = 0.5 * width / std::tan(0.5 * *angle_x);
  } else {
    return absl::InvalidArgumentError(
        "no focal length: neither fl_x nor camera_angle_x (in (0, pi)) is given");
  }
  const double fy = fl_y.value_or(fx);
  if (!(fx > 0) || !(fy > 0)) return absl::InvalidArgumentError("fl_x, fl_y must be positive");
  return Intrinsics{fx, fy, cx.value_or(width / 2.0), cy.value_or(height / 2.0), width, height};
}

// An RGBA image composited onto `background` (R, G, B), straight (not premultiplied)
// alpha, as PNG stores it.
cv::Mat CompositeOnBackground(const cv::Mat& rgba, const std::array<uint8_t, 3>& background) {
  const cv::Vec3d bgr_background(background[2], background[1], background[0]);
  cv::Mat bgr(rgba.size(), CV_8UC3);
  for (int r = 0; r < rgba.rows; ++r) {
    for (int c = 0; c < rgba.cols; ++c) {
      const cv::Vec4b& p = rgba.at<cv::Vec4b>(r, c);
      const double a = p[3] / 255.0;
      cv::Vec3b& q = bgr.at<cv::Vec3b>(r, c);
      for (int k = 0; k < 3; ++k) {
        q[k] = cv::saturate_cast<uint8_t>(a * p[k] + (1 - a) * bgr_background[k]);
      }
    }
  }
  return bgr;
}

// One frame of a transforms file as a view.
absl::StatusOr<Frame> ReadFrame(const Json& frame, const Json& file, const fs::path& dir,
                                const ImportNerfOptions& options) {
  if (!frame.is_object()) return absl::InvalidArgumentError("is not an object");
  auto path_it = frame.find("file_path");
  if (path_it == frame.end() || !path_it->is_string()) {
    return absl::InvalidArgumentError("no file_path (a string)");
  }
  IBR_ASSIGN_OR_RETURN(const Eigen::Matrix4d m, ReadTransformMatrix(frame));
  IBR_ASSIGN_OR_RETURN(const Distortion distortion, ReadDistortion(frame, file));

  Frame out;
  IBR_ASSIGN_OR_RETURN(out.view.source, FindImage(dir, path_it->get<std::string>()));
  IBR_RETURN_IF_ERROR(CheckInsideDataset(out.view.source, options.source));
  IBR_ASSIGN_OR_RETURN(std::string bytes, ReadFile(out.view.source));
  absl::StatusOr<cv::Mat> decoded =
      DecodeImage(bytes, out.view.source.string(), DecodedChannels::kAsStored);
  if (!decoded.ok() || decoded->depth() != CV_8U) {
    return absl::InvalidArgumentError(
        absl::StrCat(out.view.source.string(), ": not an 8-bit PNG or JPEG image",
                     decoded.ok() ? "" : absl::StrCat(" (", decoded.status().message(), ")")));
  }
  cv::Mat pixels = *std::move(decoded);
  const int width = pixels.cols, height = pixels.rows;
  IBR_ASSIGN_OR_RETURN(out.view.intrinsics,
                       ReadIntrinsics(frame, file, width, height, out.view.source.string()));
  const Eigen::Matrix3d world_from_cam = m.topLeftCorner<3, 3>() * kFlipYZ;
  out.view.cam_from_world.rotation = Eigen::Quaterniond(world_from_cam.transpose()).normalized();
  out.view.cam_from_world.translation =
      -(out.view.cam_from_world.rotation * Eigen::Vector3d(m.topRightCorner<3, 1>()));
  out.view.name = fs::relative(out.view.source, options.source).generic_string();

  const bool distorted =
      distortion[0] != 0 || distortion[1] != 0 || distortion[2] != 0 || distortion[3] != 0;
  cv::Mat mask;  // an RGBA image's foreground: its alpha kept
  if (pixels.channels() == 4) {
    mask = MaskFromAlpha(pixels);
    pixels = CompositeOnBackground(pixels, options.background);
    out.view.name = fs::path(out.view.name).replace_extension(".png").generic_string();
    out.rgba = true;
  } else if (pixels.channels() != 3) {
    return absl::InvalidArgumentError(absl::StrFormat("%s has %d channels (3 or 4 are read)",
                                                      out.view.source.string(), pixels.channels()));
  }
  if (distorted) {
    const Intrinsics& k = out.view.intrinsics;
    const ColmapCamera camera{
        CameraId(1),
        ColmapCameraModel::kOpenCv,
        width,
        height,
        {k.fx, k.fy, k.cx, k.cy, distortion[0], distortion[1], distortion[2], distortion[3]}};
    pixels = UndistortColmapImage(pixels, camera);
    // Remapped as the image is (outside it: background), then thresholded again.
    if (!mask.empty()) mask = UndistortColmapImage(mask, camera) >= 128;
    out.undistorted = true;
  }
  if (!mask.empty()) {
    IBR_ASSIGN_OR_RETURN(out.view.mask, EncodeMask(mask));
  }
  if (out.rgba || distorted) {
    IBR_ASSIGN_OR_RETURN(out.view.bytes, EncodeImage(pixels, EncodingFromName(out.view.name)));
  }
  return out;
}

// What a transforms file may say about the scene's extent: `near` and `far`
// (scene units along the optical axis), or instant-ngp's `aabb_scale` (the
// scene fits a cube of that side in its unit space, which is ours scaled by
// `scale`, 0.33 by default, and shifted by `offset`, 0.5 on every axis).
struct Bounds {
  std::optional<double> near, far;
  std::optional<Eigen::Vector3d> box_centre;
  double box_half = 0;
};

absl::Status ReadBounds(const Json& file, const fs::path& path, Bounds& bounds) {
  auto number = [&](const char* key) -> absl::StatusOr<std::optional<double>> {
    auto it = file.find(key);
    if (it == file.end()) return std::nullopt;
    if (!it->is_number() || !std::isfinite(it->get<double>())) {
      return absl::InvalidArgumentError(
          absl::StrCat(path.string(), ": ", key, " is not a finite number"));
    }
    return it->get<double>();
  };
  IBR_ASSIGN_OR_RETURN(std::optional<double> near, number("near"));
  IBR_ASSIGN_OR_RETURN(std::optional<double> far, number("far"));
  if (near.has_value() != far.has_value() || (near && !(*near > 0 && *far > *near))) {
    return absl::InvalidArgumentError(
        absl::StrCat(path.string(), ": near and far must come together, 0 < near < far"));
  }
  if (near) bounds.near = near, bounds.far = far;
  IBR_ASSIGN_OR_RETURN(std::optional<double> aabb, number("aabb_scale"));
  if (!aabb) return absl::OkStatus();
  IBR_ASSIGN_OR_RETURN(std::optional<double> scale, number("scale"));
  Eigen::Vector3d offset(0.5, 0.5, 0.5);
  if (auto it = file.find("offset"); it != file.end()) {
    if (!it->is_array() || it->size() != 3 || !(*it)[0].is_number() || !(*it)[1].is_number() ||
        !(*it)[2].is_number()) {
      return absl::InvalidArgumentError(path.string() + ": offset is not 3 numbers");
    }
    offset =
        Eigen::Vector3d((*it)[0].get<double>(), (*it)[1].get<double>(), (*it)[2].get<double>());
  }
  const double s = scale.value_or(0.33);
  if (!(*aabb > 0) || !(s > 0)) {
    return absl::InvalidArgumentError(path.string() + ": aabb_scale and scale must be positive");
  }
  bounds.box_centre = (Eigen::Vector3d(0.5, 0.5, 0.5) - offset) / s;
  bounds.box_half = 0.5 * *aabb / s;
  return absl::OkStatus();
}

// The point nearest every optical axis (least squares), when the cameras
// converge on one as an object capture's do: at least 3 views, axes spread
// over more than a few degrees, the point in front of every camera and near
// every axis. Its depth in the views is {min, max} over them.
std::optional<std::pair<double, double>> ConvergenceDepths(const std::vector<DatasetView>& views) {
  if (views.size() < 3) return std::nullopt;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> axes;  // centre, direction
  for (const DatasetView& view : views) {
    const Eigen::Matrix3d world_from_cam =
        view.cam_from_world.rotation.toRotationMatrix().transpose();
    const Eigen::Vector3d centre = -(world_from_cam * view.cam_from_world.translation);
    const Eigen::Vector3d axis = world_from_cam.col(2);
    const Eigen::Matrix3d across = Eigen::Matrix3d::Identity() - axis * axis.transpose();
    a += across;
    b += across * centre;
    axes.emplace_back(centre, axis);
  }
  // Parallel axes leave `a` singular along them: a forward-facing capture.
  const double spread = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(a).eigenvalues()(0);
  if (!(spread > 0.01 * views.size())) return std::nullopt;
  const Eigen::Vector3d point = a.ldlt().solve(b);
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (const auto& [centre, axis] : axes) {
    const double depth = axis.dot(point - centre);
    const double off_axis = (point - centre - depth * axis).norm();
    if (!(depth > 0) || off_axis > 0.25 * depth) return std::nullopt;
    lo = std::min(lo, depth);
    hi = std::max(hi, depth);
  }
  return std::pair{lo, hi};
}

// The depth range of an object capture: from half the nearest view's depth of
// the point the cameras converge on to 1.5 times the farthest's (the Blender
// scenes, cameras 4 from the object: 2 to 6, the range NeRF uses for them).
std::optional<DepthRange> ConvergenceDepthRange(const std::vector<DatasetView>& views) {
  const std::optional<std::pair<double, double>> depths = ConvergenceDepths(views);
  if (!depths) return std::nullopt;
  return DepthRange{0.5 * depths->first, 1.5 * depths->second};
}

// The range that near/far keys give, or else that an aabb_scale box gives: to
// the farthest of its corners in any view, from the convergence range's near
// (or a thousandth of that far).
std::optional<DepthRange> DeclaredDepthRange(const Bounds& bounds,
                                             const std::vector<DatasetView>& views) {
  if (bounds.near) return DepthRange{*bounds.near, *bounds.far};
  if (!bounds.box_centre || views.empty()) return std::nullopt;
  double far = 0;
  for (const DatasetView& view : views) {
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d sign((corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1,
                                 (corner & 4) ? 1 : -1);
      const Eigen::Vector3d x =
          view.cam_from_world.rotation * (*bounds.box_centre + bounds.box_half * sign) +
          view.cam_from_world.translation;
      far = std::max(far, x.z());
    }
  }
  if (!(far > 0)) return std::nullopt;
  const std::optional<DepthRange> converged = ConvergenceDepthRange(views);
  const double near = converged && converged->near < far ? converged->near : far / 1000;
  return DepthRange{near, far};
}

}  // namespace

Eigen::Matrix4d NerfTransformFromCamera(const Camera& camera) {
  const Rigid3d& cam_from_world = camera.cam_from_world();
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = cam_from_world.rotation.toRotationMatrix().transpose() * kFlipYZ;
  m.topRightCorner<3, 1>() = camera.Center();
  return m;
}

absl::StatusOr<ImportNerfSummary> ImportNerf(const ImportNerfOptions& options) {
  if (options.depth_range) {
    const DepthRange& range = *options.depth_range;
    if (!(range.near > 0) || !(range.far > range.near) || !std::isfinite(range.far)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("ImportNerfOptions.depth_range %g,%g: need 0 < near < far, both finite",
                          range.near, range.far));
    }
  }
  std::error_code ec;
  // (file, its frames are targets)
  std::vector<std::pair<fs::path, bool>> files;
  const bool standard = options.split == DatasetSplit::kStandard;
  if (fs::is_regular_file(options.source / "transforms.json", ec)) {
    if (standard) {
      return absl::InvalidArgumentError(absl::StrCat(
          (options.source / "transforms.json").string(),
          ": one transforms file has no test split (ImportNerfOptions.split standard needs "
          "transforms_test.json)"));
    }
    files.emplace_back(options.source / "transforms.json", false);
  } else {
    for (const char* split : {"train", "val", "test"}) {
      const fs::path path = options.source / absl::StrCat("transforms_", split, ".json");
      if (fs::is_regular_file(path, ec)) {
        files.emplace_back(path, standard && std::string(split) == "test");
      } else if (std::string(split) != "val") {
        return absl::NotFoundError(absl::StrCat(
            options.source.string(), ": no transforms.json, and ", path.filename().string(),
            " is missing (the split layout needs transforms_train.json and "
            "transforms_test.json)"));
      }
    }
  }
  ImportNerfSummary summary;
  std::vector<DatasetView> views;
  Bounds bounds;
  for (const auto& [path, targets] : files) {
    summary.files.push_back(path);
    IBR_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
    Json file;
    try {
      file = Json::parse(text);
    } catch (const Json::parse_error& e) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s: not JSON (at byte %d): %s", path.string(), e.byte, e.what()));
    }
    IBR_RETURN_IF_ERROR(ReadBounds(file, path, bounds));
    auto frames = file.find("frames");
    if (!file.is_object() || frames == file.end() || !frames->is_array()) {
      return absl::InvalidArgumentError(path.string() + ": no frames array");
    }
    for (size_t i = 0; i < frames->size(); ++i) {
      absl::StatusOr<Frame> frame = ReadFrame((*frames)[i], file, path.parent_path(), options);
      if (!frame.ok()) {
        return Annotate(frame.status(), absl::StrFormat("%s: frames[%d]", path.string(), i));
      }
      frame->view.label = absl::StrFormat("%s: frames[%d]", path.string(), i);
      frame->view.target = targets;
      summary.composited += frame->rgba ? 1 : 0;
      summary.undistorted += frame->undistorted ? 1 : 0;
      views.push_back(std::move(frame->view));
    }
  }
  std::optional<DepthRange> range = options.depth_range;
  summary.depth_range_from = "ImportNerfOptions.depth_range";
  if (!range) {
    range = DeclaredDepthRange(bounds, views);
    summary.depth_range_from = bounds.near ? "the near and far keys" : "the aabb_scale box";
  }
  if (!range) {
    range = ConvergenceDepthRange(views);
    summary.depth_range_from = "the point the cameras converge on";
  }
  if (!range) {
    return absl::InvalidArgumentError(absl::StrCat(
        "ImportNerfOptions.depth_range is not set, and ", summary.files.front().string(),
        " gives none: no near and far keys, no aabb_scale, and the cameras do not converge on "
        "one point (as an object capture's do); give the scene's NEAR,FAR along the optical "
        "axis"));
  }
  summary.depth_range = *range;
  for (DatasetView& view : views) view.depth_range = *range;
  DatasetSceneOptions scene{options.out, options.scene_name, options.force};
  scene.dataset_root = options.source;
  return WriteDatasetScene(views, scene, std::move(summary));
}

}  // namespace ibr
