#include "scene/io/colmap_binary.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/status.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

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
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %d bytes after the last record (byte %d of %d)", file_,
                        data_.size() - offset_, offset_, data_.size()));
  }

  absl::Status Error(absl::string_view field, absl::string_view message) const {
    return absl::InvalidArgumentError(absl::StrCat(Where(), ": field ", field, ": ", message));
  }
  // "FILE: image 2 of 5 (byte 170)", for errors from the shared checks.
  std::string Where() const { return record_.empty() ? file_ : absl::StrCat(file_, ": ", record_); }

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
    const ColmapCameraModelInfo* info = FindColmapCameraModel(model_id);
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
    IBR_RETURN_IF_ERROR(Annotate(CheckColmapImageSize(static_cast<int64_t>(std::min(width, kMax)),
                                                      static_cast<int64_t>(std::min(height, kMax))),
                                 in.Where()));
    camera.width = static_cast<int>(width);
    camera.height = static_cast<int>(height);
    for (size_t k = 0; k < info->num_params; ++k) {
      IBR_ASSIGN_OR_RETURN(double value, in.Double(absl::StrCat("params[", k, "]")));
      camera.params.push_back(value);
    }
    IBR_RETURN_IF_ERROR(Annotate(AddColmapCamera(std::move(camera), model), in.Where()));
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
    IBR_RETURN_IF_ERROR(Annotate(CheckColmapImage(image, model, seen_ids, seen_names), in.Where()));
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
  SortColmapImages(model);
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

}  // namespace

absl::StatusOr<ColmapModel> ReadColmapBinary(const fs::path& dir) {
  return ReadColmapFiles(
      dir, {ColmapFormat::kBinary, ParseCamerasBinary, ParseImagesBinary, ParsePoints3DBinary});
}

absl::Status WriteColmapBinary(const fs::path& dir, const ColmapModel& model) {
  std::string cameras;
  Put<uint64_t>(cameras, model.cameras.size());
  for (const ColmapCamera& camera : model.cameras) {
    Put<uint32_t>(cameras, camera.id.value());
    Put<int32_t>(cameras, ColmapCameraModelInfoOf(camera.model).id);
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
    Put<double>(points, 0.0);  // reprojection error: not kept
    Put<uint64_t>(points, 0);  // track: not kept
  }
  IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / "cameras.bin", cameras));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / "images.bin", images));
  return WriteFileAtomic(dir / "points3D.bin", points);
}

}  // namespace ibr
