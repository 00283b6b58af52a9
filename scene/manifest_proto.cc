#include "scene/manifest_proto.h"

#include <glog/logging.h>
#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/sha256.h"
#include "common/status.h"

// Every conversion between the ibr.v1 messages and the scene types is here,
// so that no other file of scene/, render/ or buffer/ sees a protobuf type.

namespace ibr {
namespace {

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
    if (image.depth.has_value()) {
      v1::DepthMap* depth = out->mutable_depth();
      depth->set_encoding(image.depth->encoding == DepthEncoding::kInverse16Confidence8
                              ? v1::DEPTH_ENCODING_PNG_INVERSE16_CONFIDENCE8
                              : v1::DEPTH_ENCODING_PNG_INVERSE16_CONFIDENCE8_PROVENANCE8);
      depth->set_byte_size(image.depth->byte_size);
      depth->set_sha256(image.depth->sha256);
      depth->set_inputs_sha256(image.depth->inputs_sha256);
    }
    if (image.mask.has_value()) {
      out->mutable_mask()->set_byte_size(image.mask->byte_size);
      out->mutable_mask()->set_sha256(image.mask->sha256);
    }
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
      return absl::InvalidArgumentError(
          absl::StrFormat("cameras (id %d).intrinsics: %dx%d exceeds the %d pixel limit per side",
                          camera.id(), k.width(), k.height(), kMaxSide));
    }
    manifest.cameras.push_back({CameraId(camera.id()), Intrinsics{k.fx(), k.fy(), k.cx(), k.cy(),
                                                                  static_cast<int>(k.width()),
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
    if (image.has_depth()) {
      const v1::DepthMap& depth = image.depth();
      DepthEncoding encoding;
      switch (depth.encoding()) {
        case v1::DEPTH_ENCODING_PNG_INVERSE16_CONFIDENCE8:
          encoding = DepthEncoding::kInverse16Confidence8;
          break;
        case v1::DEPTH_ENCODING_PNG_INVERSE16_CONFIDENCE8_PROVENANCE8:
          encoding = DepthEncoding::kInverse16Confidence8Provenance8;
          break;
        default:
          return absl::InvalidArgumentError(absl::StrFormat(
              "images (id %d, '%s').depth.encoding: must be "
              "DEPTH_ENCODING_PNG_INVERSE16_CONFIDENCE8 or "
              "DEPTH_ENCODING_PNG_INVERSE16_CONFIDENCE8_PROVENANCE8",
              image.id(), image.name()));
      }
      out.depth =
          DepthMapFile{depth.byte_size(), depth.sha256(), depth.inputs_sha256(), encoding};
    }
    if (image.has_mask()) out.mask = MaskFile{image.mask().byte_size(), image.mask().sha256()};
    manifest.images.push_back(std::move(out));
  }
  manifest.depth_range = {proto.depth_range().near(), proto.depth_range().far()};
  return manifest;
}

}  // namespace

v1::SceneManifest ManifestToProto(const SceneManifest& manifest) {
  return ToProtoUnchecked(manifest);
}

absl::StatusOr<SceneManifest> ManifestFromProto(const v1::SceneManifest& proto) {
  IBR_ASSIGN_OR_RETURN(SceneManifest manifest, FromProtoUnchecked(proto));
  IBR_RETURN_IF_ERROR(ValidateManifest(manifest));
  return manifest;
}

std::string ManifestToJson(const SceneManifest& manifest) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  options.always_print_enums_as_ints = false;
  std::string json;
  CHECK(
      google::protobuf::util::MessageToJsonString(ToProtoUnchecked(manifest), &json, options).ok());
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

}  // namespace ibr
