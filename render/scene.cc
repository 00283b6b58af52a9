#include "render/scene.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <glog/logging.h>
#include <google/protobuf/util/json_util.h>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "common/status.h"
#include "ibr/v1/scene.pb.h"
#include "render/scene_proto.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

constexpr double kUnitQuaternionTolerance = 1e-6;

bool AllFinite(std::initializer_list<double> values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

std::string ImageLabel(size_t index, const ReferenceImage& image) {
  return absl::StrFormat("images[%d] (id %d, '%s')", index, image.id.value(), image.name);
}

absl::Status ValidateDepthRange(const DepthRange& range, absl::string_view field) {
  if (!AllFinite({range.near, range.far}) || !(range.near > 0) || !(range.far > range.near)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: near %g, far %g: need 0 < near < far, both finite", field, range.near, range.far));
  }
  return absl::OkStatus();
}

// A name from a manifest becomes a path under images/, so it must not escape it.
absl::Status ValidateImageName(const std::string& name) {
  if (name.empty()) return absl::InvalidArgumentError("name is empty");
  if (name.front() == '/' || absl::StrContains(name, '\\') ||
      name.find('\0') != std::string::npos) {
    return absl::InvalidArgumentError("name must be a relative path with '/' separators");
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
  std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
  return absl::EndsWith(lower, ".jpg") || absl::EndsWith(lower, ".jpeg") ? ImageEncoding::kJpeg
                                                                          : ImageEncoding::kPng;
}

// -0.0 becomes +0.0: the JSON round trip does not keep the sign of zero, and
// the scene id (a hash of the binary form) must survive it.
double Canonical(double v) { return v == 0 ? 0.0 : v; }

v1::SceneManifest ToProtoUnchecked(const SceneManifest& manifest) {
  v1::SceneManifest proto;
  proto.set_name(manifest.name);
  for (const SceneCamera& camera : manifest.cameras) {
    v1::Camera* out = proto.add_cameras();
    out->set_id(camera.id.value());
    const Intrinsics& k = camera.intrinsics;
    v1::Intrinsics* intrinsics = out->mutable_intrinsics();
    intrinsics->set_fx(Canonical(k.fx));
    intrinsics->set_fy(Canonical(k.fy));
    intrinsics->set_cx(Canonical(k.cx));
    intrinsics->set_cy(Canonical(k.cy));
    intrinsics->set_width(static_cast<uint32_t>(k.width));
    intrinsics->set_height(static_cast<uint32_t>(k.height));
  }
  for (const ReferenceImage& image : manifest.images) {
    v1::ReferenceImage* out = proto.add_images();
    out->set_id(image.id.value());
    out->set_name(image.name);
    out->set_camera_id(image.camera_id.value());
    const Eigen::Quaterniond& q = image.cam_from_world.rotation;
    const Eigen::Vector3d& t = image.cam_from_world.translation;
    v1::Pose* pose = out->mutable_pose();
    pose->set_qw(Canonical(q.w()));
    pose->set_qx(Canonical(q.x()));
    pose->set_qy(Canonical(q.y()));
    pose->set_qz(Canonical(q.z()));
    pose->set_tx(Canonical(t.x()));
    pose->set_ty(Canonical(t.y()));
    pose->set_tz(Canonical(t.z()));
    out->mutable_depth_range()->set_near(Canonical(image.depth_range.near));
    out->mutable_depth_range()->set_far(Canonical(image.depth_range.far));
    out->set_encoding(image.encoding == ImageEncoding::kJpeg ? v1::ENCODING_JPEG
                                                             : v1::ENCODING_PNG);
    out->set_byte_size(image.byte_size);
    out->set_sha256(image.sha256);
  }
  proto.mutable_depth_range()->set_near(Canonical(manifest.depth_range.near));
  proto.mutable_depth_range()->set_far(Canonical(manifest.depth_range.far));
  return proto;
}

absl::StatusOr<SceneManifest> FromProtoUnchecked(const v1::SceneManifest& proto) {
  SceneManifest manifest;
  manifest.name = proto.name();
  for (const v1::Camera& camera : proto.cameras()) {
    const v1::Intrinsics& k = camera.intrinsics();
    constexpr uint32_t kMaxSide = 1 << 16;
    if (k.width() > kMaxSide || k.height() > kMaxSide) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "cameras (id %d).intrinsics: %dx%d exceeds the %d pixel limit per side", camera.id(),
          k.width(), k.height(), kMaxSide));
    }
    manifest.cameras.push_back(
        {CameraId(camera.id()),
         Intrinsics{k.fx(), k.fy(), k.cx(), k.cy(), static_cast<int>(k.width()),
                    static_cast<int>(k.height())}});
  }
  for (const v1::ReferenceImage& image : proto.images()) {
    ReferenceImage out;
    out.id = ImageId(image.id());
    out.name = image.name();
    out.camera_id = CameraId(image.camera_id());
    const v1::Pose& pose = image.pose();
    // Kept as written (not normalized) so that validation can refuse a bad norm.
    out.cam_from_world.rotation = Eigen::Quaterniond(pose.qw(), pose.qx(), pose.qy(), pose.qz());
    out.cam_from_world.translation = Eigen::Vector3d(pose.tx(), pose.ty(), pose.tz());
    out.depth_range = {image.depth_range().near(), image.depth_range().far()};
    switch (image.encoding()) {
      case v1::ENCODING_PNG:
        out.encoding = ImageEncoding::kPng;
        break;
      case v1::ENCODING_JPEG:
        out.encoding = ImageEncoding::kJpeg;
        break;
      default:
        return absl::InvalidArgumentError(
            absl::StrFormat("images (id %d, '%s').encoding: must be ENCODING_PNG or ENCODING_JPEG",
                            image.id(), image.name()));
    }
    out.byte_size = image.byte_size();
    out.sha256 = image.sha256();
    manifest.images.push_back(std::move(out));
  }
  manifest.depth_range = {proto.depth_range().near(), proto.depth_range().far()};
  return manifest;
}

}  // namespace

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

Camera SceneManifest::CameraOf(const ReferenceImage& image) const {
  const SceneCamera* camera = FindCamera(image.camera_id);
  CHECK(camera != nullptr) << "image " << image.id << " refers to unknown camera "
                           << image.camera_id << " (manifest not validated?)";
  return Camera(camera->intrinsics, image.cam_from_world);
}

fs::path Scene::ImagePath(const ReferenceImage& image) const {
  return dir / kImagesDirName / image.name;
}

v1::SceneManifest ManifestToProto(const SceneManifest& manifest) {
  return ToProtoUnchecked(manifest);
}

absl::StatusOr<SceneManifest> ManifestFromProto(const v1::SceneManifest& proto) {
  IBR_ASSIGN_OR_RETURN(SceneManifest manifest, FromProtoUnchecked(proto));
  IBR_RETURN_IF_ERROR(ValidateManifest(manifest));
  return manifest;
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
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s.fx/fy: focal length must be positive and finite, got fx=%g fy=%g", field, k.fx,
          k.fy));
    }
    if (!AllFinite({k.cx, k.cy})) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".cx/cy: not finite"));
    }
    if (k.width <= 0 || k.height <= 0) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s.width/height: must be positive, got %dx%d", field, k.width, k.height));
    }
  }
  std::set<std::string> names;
  for (size_t i = 0; i < manifest.images.size(); ++i) {
    const ReferenceImage& image = manifest.images[i];
    const std::string label = ImageLabel(i, image);
    if (!image.id.IsValid()) {
      return absl::InvalidArgumentError(absl::StrCat(label, ".id: reserved value"));
    }
    if (i > 0 && !(manifest.images[i - 1].id < image.id)) {
      return absl::InvalidArgumentError(absl::StrCat(
          label, ".id: ids must be unique and ascending (previous is ",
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
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s.pose.qw/qx/qy/qz: quaternion norm is %.9g, must be 1 (to %g)", label, q.norm(),
          kUnitQuaternionTolerance));
    }
    if (!AllFinite({t.x(), t.y(), t.z()})) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, ".pose.tx/ty/tz: translation is not finite"));
    }
    IBR_RETURN_IF_ERROR(ValidateDepthRange(image.depth_range, label + ".depth_range"));
    if (image.sha256.size() != 64 ||
        image.sha256.find_first_not_of("0123456789abcdef") != std::string::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, ".sha256: must be 64 lower-case hex characters"));
    }
    if (image.byte_size == 0) {
      return absl::InvalidArgumentError(absl::StrCat(label, ".byte_size: must be positive"));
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

std::string ManifestToJson(const SceneManifest& manifest) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  options.always_print_enums_as_ints = false;
  std::string json;
  CHECK(google::protobuf::util::MessageToJsonString(ToProtoUnchecked(manifest), &json, options).ok());
  return json;
}

absl::StatusOr<SceneManifest> ManifestFromJson(absl::string_view json, absl::string_view source) {
  v1::SceneManifest proto;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  auto parsed = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(json.data(), json.size()), &proto, options);
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(source, ": not a valid ibr.v1.SceneManifest: ", parsed.message().as_string()));
  }
  absl::StatusOr<SceneManifest> manifest = FromProtoUnchecked(proto);
  if (!manifest.ok()) return Annotate(manifest.status(), source);
  IBR_RETURN_IF_ERROR(Annotate(ValidateManifest(*manifest), source));
  return manifest;
}

std::string SerializeManifest(const SceneManifest& manifest) {
  std::string bytes;
  google::protobuf::io::StringOutputStream stream(&bytes);
  google::protobuf::io::CodedOutputStream coded(&stream);
  coded.SetSerializationDeterministic(true);
  CHECK(ToProtoUnchecked(manifest).SerializeToCodedStream(&coded));
  coded.Trim();
  return bytes;
}

std::string SceneIdOf(const SceneManifest& manifest) {
  return Sha256Hex(SerializeManifest(manifest));
}

absl::StatusOr<std::string> EncodeImage(const cv::Mat& bgr, ImageEncoding encoding) {
  CHECK_EQ(bgr.type(), CV_8UC3);
  std::vector<uchar> buffer;
  std::vector<int> params;
  const char* ext = ".png";
  if (encoding == ImageEncoding::kJpeg) {
    ext = ".jpg";
    params = {cv::IMWRITE_JPEG_QUALITY, 95};
  } else {
    params = {cv::IMWRITE_PNG_COMPRESSION, 6};
  }
  if (!cv::imencode(ext, bgr, buffer, params)) {
    return absl::InternalError(absl::StrCat("cannot encode image as ", ext));
  }
  return std::string(buffer.begin(), buffer.end());
}

absl::StatusOr<cv::Mat> DecodeImage(absl::string_view bytes, absl::string_view source) {
  cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
  cv::Mat image = cv::imdecode(raw, cv::IMREAD_COLOR);
  if (image.empty()) {
    return absl::DataLossError(absl::StrCat(source, ": cannot decode as PNG or JPEG"));
  }
  return image;
}

namespace {

// Checks one image file against its manifest entry; returns the decoded image.
absl::StatusOr<cv::Mat> VerifyImageFile(const Scene& scene, size_t index,
                                        const ReferenceImage& image) {
  const fs::path path = scene.ImagePath(image);
  const std::string label = absl::StrCat(path.string(), " (", kManifestFileName, " ",
                                         ImageLabel(index, image), ")");
  absl::StatusOr<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) {
    return absl::Status(bytes.status().code(), absl::StrCat(label, ": cannot read the file"));
  }
  if (bytes->size() != image.byte_size) {
    return absl::DataLossError(absl::StrFormat("%s.byte_size: manifest says %d bytes, file has %d",
                                               label, image.byte_size, bytes->size()));
  }
  std::string digest = Sha256Hex(*bytes);
  if (digest != image.sha256) {
    return absl::DataLossError(absl::StrFormat(
        "%s.sha256: mismatch: manifest says %s, file hashes to %s", label, image.sha256, digest));
  }
  IBR_ASSIGN_OR_RETURN(cv::Mat decoded, DecodeImage(*bytes, label));
  const Intrinsics& k = scene.manifest.FindCamera(image.camera_id)->intrinsics;
  if (decoded.cols != k.width || decoded.rows != k.height) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: image is %dx%d pixels but its camera %d (cameras.intrinsics.width/height) says %dx%d",
        label, decoded.cols, decoded.rows, image.camera_id.value(), k.width, k.height));
  }
  return decoded;
}

}  // namespace

absl::StatusOr<Scene> LoadScene(const fs::path& dir, const LoadSceneOptions& options) {
  Scene scene;
  scene.dir = dir;
  const fs::path manifest_path = dir / kManifestFileName;
  absl::StatusOr<std::string> json = ReadFile(manifest_path);
  if (!json.ok()) {
    return absl::Status(json.status().code(),
                        absl::StrCat(manifest_path.string(),
                                     ": cannot read the scene manifest (is ", dir.string(),
                                     " a scene directory?)"));
  }
  IBR_ASSIGN_OR_RETURN(scene.manifest, ManifestFromJson(*json, manifest_path.string()));
  for (size_t i = 0; i < scene.manifest.images.size(); ++i) {
    const ReferenceImage& image = scene.manifest.images[i];
    std::error_code ec;
    if (!fs::exists(scene.ImagePath(image), ec)) {
      if (options.require_all_images) {
        return absl::NotFoundError(absl::StrCat(scene.ImagePath(image).string(), " (",
                                                kManifestFileName, " ", ImageLabel(i, image),
                                                "): file is missing"));
      }
      continue;
    }
    if (options.verify_images) IBR_RETURN_IF_ERROR(VerifyImageFile(scene, i, image).status());
    scene.present.push_back(image.id);
  }
  return scene;
}

absl::StatusOr<cv::Mat> LoadImage(const Scene& scene, const ReferenceImage& image) {
  size_t index = static_cast<size_t>(&image - scene.manifest.images.data());
  CHECK_LT(index, scene.manifest.images.size()) << "image not of this scene";
  return VerifyImageFile(scene, index, image);
}

absl::Status WriteReferenceImage(const fs::path& images_dir, const cv::Mat& bgr,
                                 ReferenceImage& image) {
  IBR_RETURN_IF_ERROR(Annotate(ValidateImageName(image.name), "image name '" + image.name + "'"));
  image.encoding = EncodingFromName(image.name);
  IBR_ASSIGN_OR_RETURN(std::string bytes, EncodeImage(bgr, image.encoding));
  const fs::path path = images_dir / image.name;
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  IBR_RETURN_IF_ERROR(WriteFileAtomic(path, bytes));
  image.byte_size = bytes.size();
  image.sha256 = Sha256Hex(bytes);
  return absl::OkStatus();
}

absl::Status WriteManifest(const fs::path& dir, const SceneManifest& manifest) {
  IBR_RETURN_IF_ERROR(Annotate(ValidateManifest(manifest), "refusing to write an invalid manifest"));
  return WriteFileAtomic(dir / kManifestFileName, ManifestToJson(manifest));
}

}  // namespace ibr
