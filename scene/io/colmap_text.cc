#include "scene/io/colmap_text.h"

#include <cmath>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/fs.h"
#include "common/status.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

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
  // `status` (from a check shared with the binary format) with this line's place.
  absl::Status Locate(const absl::Status& status) const {
    return Annotate(status, absl::StrCat(file_, ":", number_));
  }
  absl::Status ExpectFields(size_t at_least, absl::string_view layout) const {
    if (fields_.size() >= at_least) return absl::OkStatus();
    return Error(absl::StrFormat("expected at least %d fields (%s), got %d", at_least, layout,
                                 fields_.size()));
  }
  absl::StatusOr<double> Double(size_t i, absl::string_view name) const {
    double value;
    if (!absl::SimpleAtod(fields_[i], &value) || !std::isfinite(value)) {
      return Error(
          absl::StrFormat("field %d (%s) is not a finite number: '%s'", i + 1, name, fields_[i]));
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
  for (const auto& [number, text] : lines) {
    Line line(path.string(), number, text);
    IBR_RETURN_IF_ERROR(line.ExpectFields(4, "CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]"));
    ColmapCamera camera;
    IBR_ASSIGN_OR_RETURN(uint32_t id, line.Id(0, "CAMERA_ID"));
    camera.id = CameraId(id);
    const ColmapCameraModelInfo* info = FindColmapCameraModel(line.field(1));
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
    IBR_RETURN_IF_ERROR(line.Locate(CheckColmapImageSize(width, height)));
    camera.width = static_cast<int>(width);
    camera.height = static_cast<int>(height);
    for (size_t i = 4; i < line.size(); ++i) {
      IBR_ASSIGN_OR_RETURN(double value, line.Double(i, "PARAMS"));
      camera.params.push_back(value);
    }
    IBR_RETURN_IF_ERROR(line.Locate(AddColmapCamera(std::move(camera), model)));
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
    image.cam_from_world.rotation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    static constexpr const char* kTNames[] = {"TX", "TY", "TZ"};
    for (int k = 0; k < 3; ++k) {
      IBR_ASSIGN_OR_RETURN(image.cam_from_world.translation[k], line.Double(5 + k, kTNames[k]));
    }
    IBR_ASSIGN_OR_RETURN(uint32_t camera_id, line.Id(8, "CAMERA_ID"));
    image.camera_id = CameraId(camera_id);
    image.name = std::string(line.field(9));
    IBR_RETURN_IF_ERROR(line.Locate(CheckColmapImage(image, model, seen_ids, seen_names)));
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
  SortColmapImages(model);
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

}  // namespace

absl::StatusOr<ColmapModel> ReadColmapText(const fs::path& dir) {
  return ReadColmapFiles(dir, {ColmapFormat::kText, ParseCameras, ParseImages, ParsePoints3D});
}

absl::Status WriteColmapText(const fs::path& dir, const ColmapModel& model) {
  for (const ColmapImage& image : model.images) {
    if (image.name.find_first_of(" \t\n") != std::string::npos) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "image %d: name '%s' has whitespace, which the text format cannot hold (write the "
          "binary format)",
          image.id.value(), image.name));
    }
  }
  std::string cameras =
      "# Camera list with one line of data per camera:\n"
      "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n";
  for (const ColmapCamera& camera : model.cameras) {
    absl::StrAppend(&cameras, camera.id.value(), " ", ColmapCameraModelInfoOf(camera.model).name,
                    " ", camera.width, " ", camera.height);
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
    absl::StrAppend(&images, image.id.value(), " ", FormatDouble(q.w()), " ", FormatDouble(q.x()),
                    " ", FormatDouble(q.y()), " ", FormatDouble(q.z()), " ", FormatDouble(t.x()),
                    " ", FormatDouble(t.y()), " ", FormatDouble(t.z()), " ",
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
    absl::StrAppend(&points, id, " ", FormatDouble(point.xyz.x()), " ", FormatDouble(point.xyz.y()),
                    " ", FormatDouble(point.xyz.z()), " 128 128 128 0\n");
  }
  IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / "cameras.txt", cameras));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / "images.txt", images));
  return WriteFileAtomic(dir / "points3D.txt", points);
}

}  // namespace ibr
