#include "scene/io/colmap.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <limits>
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
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "common/stats.h"
#include "common/status.h"
#include "scene/image_header.h"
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

// Checks shared by the text and the binary reader. Their messages say what is
// wrong; the reader puts the place (file and line, or file and record) in front.

const ModelInfo* FindModel(absl::string_view name) {
  for (const ModelInfo& info : kModels) {
    if (name == info.name) return &info;
  }
  return nullptr;
}

absl::Status CheckImageSize(int64_t width, int64_t height) {
  if (width <= 0 || height <= 0 || width > (1 << 16) || height > (1 << 16)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("image size %dx%d is out of range", width, height));
  }
  return absl::OkStatus();
}

// Adds `camera` (its params already read) to `model`.
absl::Status AddCamera(ColmapCamera camera, ColmapModel& model) {
  const bool two_focals = camera.model == ColmapCameraModel::kPinhole ||
                          camera.model == ColmapCameraModel::kOpenCv;
  if (!(camera.params[0] > 0) || (two_focals && !(camera.params[1] > 0))) {
    return absl::InvalidArgumentError("focal length must be positive");
  }
  if (model.FindCamera(camera.id) != nullptr) {
    return absl::InvalidArgumentError(absl::StrCat("duplicate CAMERA_ID ", camera.id.value()));
  }
  model.cameras.push_back(std::move(camera));
  return absl::OkStatus();
}

// Checks an image's pose, camera and identity; normalizes its quaternion.
absl::Status CheckImage(ColmapImage& image, const ColmapModel& model,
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
    return absl::InvalidArgumentError(absl::StrCat(
        "CAMERA_ID ", image.camera_id.value(), " is not in ", model.FileName("cameras")));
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

void SortImages(ColmapModel& model) {
  std::sort(model.images.begin(), model.images.end(),
            [](const ColmapImage& a, const ColmapImage& b) { return a.id < b.id; });
}

absl::Status ParseCameras(const fs::path& path, ColmapModel& model) {
  IBR_ASSIGN_OR_RETURN(auto lines, ReadLines(path, /*skip_blank=*/true));
  for (const auto& [number, text] : lines) {
    Line line(path.string(), number, text);
    IBR_RETURN_IF_ERROR(line.ExpectFields(4, "CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]"));
    ColmapCamera camera;
    IBR_ASSIGN_OR_RETURN(uint32_t id, line.Id(0, "CAMERA_ID"));
    camera.id = CameraId(id);
    const ModelInfo* info = FindModel(line.field(1));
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
    IBR_RETURN_IF_ERROR(line.Locate(CheckImageSize(width, height)));
    camera.width = static_cast<int>(width);
    camera.height = static_cast<int>(height);
    for (size_t i = 4; i < line.size(); ++i) {
      IBR_ASSIGN_OR_RETURN(double value, line.Double(i, "PARAMS"));
      camera.params.push_back(value);
    }
    IBR_RETURN_IF_ERROR(line.Locate(AddCamera(std::move(camera), model)));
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
    IBR_RETURN_IF_ERROR(line.Locate(CheckImage(image, model, seen_ids, seen_names)));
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
  SortImages(model);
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

// COLMAP's binary files are its in-memory layout, little-endian, unpadded.
static_assert(std::endian::native == std::endian::little,
              "the COLMAP binary reader and writer assume a little-endian host");

// Reads a COLMAP binary file front to back. Every error names the file, the
// record being read (index and byte offset) and the field, and no count is
// trusted before it is checked against the bytes that are left.
class BinaryReader {
 public:
  BinaryReader(std::string file, std::string data)
      : file_(std::move(file)), data_(std::move(data)) {}

  // Names the record the next fields belong to, e.g. "image 2 of 5".
  void StartRecord(absl::string_view kind, uint64_t index, uint64_t count) {
    record_ = absl::StrFormat("%s %d of %d (byte %d)", kind, index, count, offset_);
  }

  template <typename T>
  absl::StatusOr<T> Read(absl::string_view field) {
    if (data_.size() - offset_ < sizeof(T)) {
      return Error(field, absl::StrFormat("file ends at byte %d, %d bytes short", data_.size(),
                                          sizeof(T) - (data_.size() - offset_)));
    }
    T value;
    std::memcpy(&value, data_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }

  absl::StatusOr<double> Double(absl::string_view field) {
    IBR_ASSIGN_OR_RETURN(double value, Read<double>(field));
    if (!std::isfinite(value)) return Error(field, absl::StrCat("not finite: ", value));
    return value;
  }

  // A count of records of at least `min_bytes` each that must follow.
  absl::StatusOr<uint64_t> Count(absl::string_view field, size_t min_bytes) {
    IBR_ASSIGN_OR_RETURN(uint64_t count, Read<uint64_t>(field));
    const size_t left = data_.size() - offset_;
    if (count > left / min_bytes) {
      return Error(field, absl::StrFormat("%d records of at least %d bytes each do not fit in "
                                          "the %d bytes left",
                                          count, min_bytes, left));
    }
    return count;
  }

  // A NUL-terminated string.
  absl::StatusOr<std::string> String(absl::string_view field) {
    const size_t end = data_.find('\0', offset_);
    if (end == std::string::npos) return Error(field, "no terminating NUL before the file ends");
    std::string value = data_.substr(offset_, end - offset_);
    offset_ = end + 1;
    return value;
  }

  absl::Status ExpectEnd() {
    if (offset_ == data_.size()) return absl::OkStatus();
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: %d bytes after the last record (byte %d of %d)", file_, data_.size() - offset_,
        offset_, data_.size()));
  }

  absl::Status Error(absl::string_view field, absl::string_view message) const {
    return absl::InvalidArgumentError(absl::StrCat(Where(), ": field ", field, ": ", message));
  }
  // "FILE: image 2 of 5 (byte 170)", for errors from the shared checks.
  std::string Where() const {
    return record_.empty() ? file_ : absl::StrCat(file_, ": ", record_);
  }

 private:
  std::string file_;
  std::string data_;
  size_t offset_ = 0;
  std::string record_;
};

absl::StatusOr<BinaryReader> OpenBinary(const fs::path& path) {
  IBR_ASSIGN_OR_RETURN(std::string data, ReadFile(path));
  return BinaryReader(path.string(), std::move(data));
}

// A 32-bit id that is not our invalid sentinel.
absl::StatusOr<uint32_t> BinaryId(BinaryReader& in, absl::string_view field) {
  IBR_ASSIGN_OR_RETURN(uint32_t id, in.Read<uint32_t>(field));
  if (id == CameraId::kInvalidValue) return in.Error(field, absl::StrCat("out of range: ", id));
  return id;
}

// COLMAP's camera model ids (colmap/sensor/models.h) for the models we read.
constexpr int kColmapModelIds[] = {0, 1, 2, 3, 4};  // in the order of kModels

absl::Status ParseCamerasBinary(const fs::path& path, ColmapModel& model) {
  IBR_ASSIGN_OR_RETURN(BinaryReader in, OpenBinary(path));
  // camera_id u32, model_id i32, width u64, height u64, then the params.
  IBR_ASSIGN_OR_RETURN(uint64_t count, in.Count("num_cameras", 24));
  for (uint64_t i = 0; i < count; ++i) {
    in.StartRecord("camera", i, count);
    ColmapCamera camera;
    IBR_ASSIGN_OR_RETURN(uint32_t id, BinaryId(in, "camera_id"));
    camera.id = CameraId(id);
    IBR_ASSIGN_OR_RETURN(int32_t model_id, in.Read<int32_t>("model_id"));
    const ModelInfo* info = nullptr;
    for (size_t k = 0; k < std::size(kModels); ++k) {
      if (kColmapModelIds[k] == model_id) info = &kModels[k];
    }
    if (info == nullptr) {
      return in.Error("model_id",
                      absl::StrCat("unknown or unsupported camera model id ", model_id,
                                   " (supported: 0 SIMPLE_PINHOLE, 1 PINHOLE, 2 SIMPLE_RADIAL, "
                                   "3 RADIAL, 4 OPENCV; undistort others with colmap "
                                   "image_undistorter first)"));
    }
    camera.model = info->model;
    IBR_ASSIGN_OR_RETURN(uint64_t width, in.Read<uint64_t>("width"));
    IBR_ASSIGN_OR_RETURN(uint64_t height, in.Read<uint64_t>("height"));
    constexpr uint64_t kMax = std::numeric_limits<int64_t>::max();
    IBR_RETURN_IF_ERROR(Annotate(CheckImageSize(static_cast<int64_t>(std::min(width, kMax)),
                                                static_cast<int64_t>(std::min(height, kMax))),
                                 in.Where()));
    camera.width = static_cast<int>(width);
    camera.height = static_cast<int>(height);
    for (size_t k = 0; k < info->num_params; ++k) {
      IBR_ASSIGN_OR_RETURN(double value, in.Double(absl::StrCat("params[", k, "]")));
      camera.params.push_back(value);
    }
    IBR_RETURN_IF_ERROR(Annotate(AddCamera(std::move(camera), model), in.Where()));
  }
  IBR_RETURN_IF_ERROR(in.ExpectEnd());
  if (model.cameras.empty()) return absl::InvalidArgumentError(path.string() + ": no cameras");
  return absl::OkStatus();
}

absl::Status ParseImagesBinary(const fs::path& path, ColmapModel& model) {
  IBR_ASSIGN_OR_RETURN(BinaryReader in, OpenBinary(path));
  // image_id u32, qvec f64[4], tvec f64[3], camera_id u32, name + NUL,
  // num_points2D u64: at least 73 bytes; each point2D (x, y, point3D_id) 24.
  IBR_ASSIGN_OR_RETURN(uint64_t count, in.Count("num_reg_images", 73));
  std::set<ImageId> seen_ids;
  std::set<std::string> seen_names;
  for (uint64_t i = 0; i < count; ++i) {
    in.StartRecord("image", i, count);
    ColmapImage image;
    IBR_ASSIGN_OR_RETURN(uint32_t id, BinaryId(in, "image_id"));
    image.id = ImageId(id);
    double q[4];
    for (int k = 0; k < 4; ++k) {
      IBR_ASSIGN_OR_RETURN(q[k], in.Double(absl::StrCat("qvec[", k, "]")));
    }
    image.cam_from_world.rotation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    for (int k = 0; k < 3; ++k) {
      IBR_ASSIGN_OR_RETURN(image.cam_from_world.translation[k],
                           in.Double(absl::StrCat("tvec[", k, "]")));
    }
    IBR_ASSIGN_OR_RETURN(uint32_t camera_id, BinaryId(in, "camera_id"));
    image.camera_id = CameraId(camera_id);
    IBR_ASSIGN_OR_RETURN(image.name, in.String("name"));
    IBR_RETURN_IF_ERROR(Annotate(CheckImage(image, model, seen_ids, seen_names), in.Where()));
    IBR_ASSIGN_OR_RETURN(uint64_t num_points, in.Count("num_points2D", 24));
    image.points2d.resize(num_points);
    for (uint64_t k = 0; k < num_points; ++k) {
      ColmapObservation& o = image.points2d[k];
      IBR_ASSIGN_OR_RETURN(o.xy.x(), in.Double(absl::StrCat("points2D[", k, "].x")));
      IBR_ASSIGN_OR_RETURN(o.xy.y(), in.Double(absl::StrCat("points2D[", k, "].y")));
      IBR_ASSIGN_OR_RETURN(o.point3d_id,
                           in.Read<int64_t>(absl::StrCat("points2D[", k, "].point3D_id")));
    }
    model.images.push_back(std::move(image));
  }
  IBR_RETURN_IF_ERROR(in.ExpectEnd());
  if (model.images.empty()) return absl::InvalidArgumentError(path.string() + ": no images");
  SortImages(model);
  return absl::OkStatus();
}

absl::Status ParsePoints3DBinary(const fs::path& path, ColmapModel& model) {
  IBR_ASSIGN_OR_RETURN(BinaryReader in, OpenBinary(path));
  // point3D_id u64, xyz f64[3], rgb u8[3], error f64, track_length u64: 51
  // bytes; each track element (image_id u32, point2D_idx u32) 8.
  IBR_ASSIGN_OR_RETURN(uint64_t count, in.Count("num_points3D", 51));
  for (uint64_t i = 0; i < count; ++i) {
    in.StartRecord("point3D", i, count);
    IBR_ASSIGN_OR_RETURN(uint64_t id, in.Read<uint64_t>("point3D_id"));
    if (id > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
      return in.Error("point3D_id", absl::StrCat("out of range: ", id));
    }
    ColmapPoint3D point;
    for (int k = 0; k < 3; ++k) {
      IBR_ASSIGN_OR_RETURN(point.xyz[k], in.Double(absl::StrCat("xyz[", k, "]")));
    }
    for (int k = 0; k < 3; ++k) {
      IBR_RETURN_IF_ERROR(in.Read<uint8_t>(absl::StrCat("rgb[", k, "]")).status());
    }
    IBR_RETURN_IF_ERROR(in.Read<double>("error").status());
    IBR_ASSIGN_OR_RETURN(uint64_t track_length, in.Count("track_length", 8));
    for (uint64_t k = 0; k < track_length; ++k) {
      IBR_RETURN_IF_ERROR(in.Read<uint64_t>(absl::StrCat("track[", k, "]")).status());
    }
    if (!model.points3d.emplace(static_cast<int64_t>(id), point).second) {
      return Annotate(absl::InvalidArgumentError(absl::StrCat("duplicate POINT3D_ID ", id)),
                      in.Where());
    }
  }
  return in.ExpectEnd();
}

template <typename T>
void Put(std::string& out, T value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

absl::Status WriteBinary(const fs::path& dir, const ColmapModel& model) {
  std::string cameras;
  Put<uint64_t>(cameras, model.cameras.size());
  for (const ColmapCamera& camera : model.cameras) {
    Put<uint32_t>(cameras, camera.id.value());
    for (size_t k = 0; k < std::size(kModels); ++k) {
      if (kModels[k].model == camera.model) Put<int32_t>(cameras, kColmapModelIds[k]);
    }
    Put<uint64_t>(cameras, camera.width);
    Put<uint64_t>(cameras, camera.height);
    for (double p : camera.params) Put<double>(cameras, p);
  }
  std::string images;
  Put<uint64_t>(images, model.images.size());
  for (const ColmapImage& image : model.images) {
    const Eigen::Quaterniond& q = image.cam_from_world.rotation;
    Put<uint32_t>(images, image.id.value());
    for (double v : {q.w(), q.x(), q.y(), q.z()}) Put<double>(images, v);
    for (int k = 0; k < 3; ++k) Put<double>(images, image.cam_from_world.translation[k]);
    Put<uint32_t>(images, image.camera_id.value());
    images.append(image.name);
    images.push_back('\0');
    Put<uint64_t>(images, image.points2d.size());
    for (const ColmapObservation& o : image.points2d) {
      Put<double>(images, o.xy.x());
      Put<double>(images, o.xy.y());
      Put<int64_t>(images, o.point3d_id);
    }
  }
  std::string points;
  Put<uint64_t>(points, model.points3d.size());
  for (const auto& [id, point] : model.points3d) {
    Put<uint64_t>(points, static_cast<uint64_t>(id));
    for (int k = 0; k < 3; ++k) Put<double>(points, point.xyz[k]);
    for (int k = 0; k < 3; ++k) Put<uint8_t>(points, 128);
    Put<double>(points, 0.0);     // reprojection error: not kept
    Put<uint64_t>(points, 0);     // track: not kept
  }
  IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / "cameras.bin", cameras));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / "images.bin", images));
  return WriteFileAtomic(dir / "points3D.bin", points);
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

std::string ColmapModel::FileName(absl::string_view stem) const {
  return absl::StrCat(stem, format == ColmapFormat::kBinary ? ".bin" : ".txt");
}

namespace {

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
  return absl::NotFoundError(absl::StrCat(
      dir.string(), ": no COLMAP model (looked for cameras.bin and images.bin, or cameras.txt "
                    "and images.txt)"));
}

absl::StatusOr<ColmapModel> ReadColmapModel(const fs::path& dir) {
  ColmapModel model;
  IBR_ASSIGN_OR_RETURN(model.format, DetectColmapFormat(dir));
  const bool binary = model.format == ColmapFormat::kBinary;
  const fs::path cameras = dir / model.FileName("cameras");
  const fs::path images = dir / model.FileName("images");
  const fs::path points = dir / model.FileName("points3D");
  IBR_RETURN_IF_ERROR(binary ? ParseCamerasBinary(cameras, model) : ParseCameras(cameras, model));
  IBR_RETURN_IF_ERROR(binary ? ParseImagesBinary(images, model) : ParseImages(images, model));
  if (IsFile(points)) {
    model.has_points3d = true;
    IBR_RETURN_IF_ERROR(binary ? ParsePoints3DBinary(points, model)
                               : ParsePoints3D(points, model));
  }
  return model;
}

absl::Status WriteColmapModel(const fs::path& dir, const ColmapModel& model,
                              ColmapFormat format) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return absl::PermissionDeniedError(dir.string() + ": cannot create: " + ec.message());
  if (format == ColmapFormat::kBinary) return WriteBinary(dir, model);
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

// OpenCV puts pixel centres at integer coordinates, so the principal point
// moves by -0.5.
cv::Mat UndistortColmapImage(const cv::Mat& distorted, const ColmapCamera& camera) {
  if (!InfoOf(camera.model).distorted) return distorted;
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

absl::StatusOr<ImportColmapSummary> ImportColmap(const ImportColmapOptions& options) {
  if (options.fallback_depth_range) {
    const DepthRange& r = *options.fallback_depth_range;
    if (!(r.near > 0) || !(r.far > r.near) || !std::isfinite(r.far)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "ImportColmapOptions.fallback_depth_range %g,%g: need 0 < near < far, both finite",
          r.near, r.far));
    }
  }
  IBR_ASSIGN_OR_RETURN(ColmapWorkspace workspace, FindColmapWorkspace(options.model_dir));
  fs::path images_dir = options.images_dir;
  if (images_dir.empty()) {
    if (workspace.images_dir.empty()) {
      std::vector<std::string> looked_at;
      for (const fs::path& path : workspace.images_looked_at) looked_at.push_back(path.string());
      return absl::NotFoundError(absl::StrCat(
          "ImportColmapOptions.images_dir is not set and no images folder was found beside the "
          "model ",
          workspace.model_dir.string(), " (looked for ", absl::StrJoin(looked_at, ", "), ")"));
    }
    images_dir = workspace.images_dir;
  }
  IBR_ASSIGN_OR_RETURN(ColmapModel model, ReadColmapModel(workspace.model_dir));
  // A NAME is read under images_dir and written under the output: every one is
  // checked before anything is read or written, so `../../x` or an absolute
  // NAME can neither escape the output nor leave a file behind.
  for (const ColmapImage& colmap_image : model.images) {
    if (absl::Status s = ValidateImageName(colmap_image.name); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s: image %d: NAME '%s': %s", (workspace.model_dir / model.FileName("images")).string(),
          colmap_image.id.value(), colmap_image.name, s.message()));
    }
  }
  IBR_ASSIGN_OR_RETURN(StagingDir staging, StagingDir::Create(options.out));

  SceneManifest manifest;
  manifest.name = options.scene_name.empty()
                      ? fs::absolute(options.out).lexically_normal().filename().string()
                      : options.scene_name;
  for (const ColmapCamera& camera : model.cameras) {
    manifest.cameras.push_back({camera.id, PinholePart(camera)});
  }

  ImportColmapSummary summary;
  summary.model_dir = workspace.model_dir;
  summary.images_dir = images_dir;
  summary.format = model.format;
  // The standard split of COLMAP scenes (Mip-NeRF 360's and 3DGS's `llffhold`):
  // every 8th image in name order, from the first, is held out.
  std::set<std::string> held_out;
  if (options.split == DatasetSplit::kStandard) {
    std::vector<std::string> names;
    for (const ColmapImage& image : model.images) names.push_back(image.name);
    std::sort(names.begin(), names.end());
    for (size_t i = 0; i < names.size(); i += 8) held_out.insert(names[i]);
  }
  SceneManifest targets;
  for (const ColmapImage& colmap_image : model.images) {
    const ColmapCamera& camera = *model.FindCamera(colmap_image.camera_id);
    ReferenceImage image;
    image.id = colmap_image.id;
    image.name = colmap_image.name;
    image.camera_id = colmap_image.camera_id;
    image.cam_from_world = colmap_image.cam_from_world;
    const std::string label = absl::StrFormat("%s: image %d '%s'",
                                              (workspace.model_dir / model.FileName("images")).string(),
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
                             : absl::StrCat(" has no depth information (the model has no ",
                                            model.FileName("points3D"), ")"),
          ", and ImportColmapOptions.fallback_depth_range is not set (the depth range to give "
          "such images, scene units along the optical axis)"));
    }

    const fs::path source = images_dir / colmap_image.name;
    absl::StatusOr<std::string> bytes = ReadFile(source);
    if (!bytes.ok()) return Annotate(bytes.status(), label);
    // The size from the header, against the camera, before any decode.
    absl::StatusOr<ImageHeader> header = ReadImageHeader(*bytes);
    if (!header.ok()) return Annotate(header.status(), absl::StrCat(label, ": ", source.string()));
    if (header->width != camera.width || header->height != camera.height) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s: %s is %dx%d pixels but camera %d in %s says %dx%d", label, source.string(),
          header->width, header->height, camera.id.value(), model.FileName("cameras"),
          camera.width, camera.height));
    }
    IBR_ASSIGN_OR_RETURN(cv::Mat decoded, DecodeImage(*bytes, source.string()));
    const bool target = held_out.contains(image.name);
    const fs::path images_out =
        target ? staging.path() / "targets" / kImagesDirName : staging.path() / kImagesDirName;
    const bool is_png = bytes->starts_with("\x89PNG");
    const bool is_jpeg = bytes->starts_with("\xFF\xD8\xFF");
    const bool distorted = InfoOf(camera.model).distorted;
    if (distorted || !(is_png || is_jpeg)) {
      const cv::Mat pixels = UndistortColmapImage(decoded, camera);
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
    (target ? targets : manifest).images.push_back(std::move(image));
    ++(target ? summary.targets : summary.images);
  }
  if (manifest.images.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: all %d images are held out: a scene needs at least one reference",
        workspace.model_dir.string(), summary.targets));
  }
  UpdateSceneDepthRange(manifest);
  IBR_RETURN_IF_ERROR(WriteManifest(staging.path(), manifest));
  if (!targets.images.empty()) {
    targets.cameras = manifest.cameras;
    IBR_RETURN_IF_ERROR(WriteColmapModel(staging.path() / "targets" / "sparse",
                                         ColmapModelFromManifest(targets)));
  }
  IBR_RETURN_IF_ERROR(staging.Commit(options.force));
  return summary;
}

}  // namespace ibr
