#ifndef IBR_SCENE_IO_DEPTH_IO_H_
#define IBR_SCENE_IO_DEPTH_IO_H_

#include <cstdint>
#include <filesystem>
#include <string>

#include <opencv2/core/mat.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "scene/manifest.h"
#include "scene/scene.h"

namespace ibr {

// Depth map files (scene.proto's DepthEncoding): an 8-bit PNG whose red and
// green bytes hold inverse depth quantised to 16 bits over the image's depth
// range, whose blue byte holds the confidence and, in the RGBA form that
// `ibr scene depth` writes (..._PROVENANCE8), whose alpha byte holds the
// pixel's provenance; the RGB form is still read (every depth in it
// estimated). Inverse depth, because a pixel's parallax is linear in it: one
// step is the same fraction of a pixel everywhere in the range (for a 640x480
// view with a range of 1 to 10 units, a step is 1.4e-4 of the depth at the
// far end and less nearer). Eight bits of confidence are more than rendering
// uses (a weight).

// Where a pixel's depth came from.
enum class DepthProvenance : uint8_t {
  kNone = 0,       // no depth known
  kEstimated = 1,  // matched from the image's own pixels against its neighbours
  kFused = 2,      // another image's consistent depth, reprojected into this one
  kCompleted = 3,  // inside a surface, interpolated from around it, edge-aware
  kNoSurface = 4,  // known background: no surface along the ray (depth 0)
};
constexpr int kDepthProvenanceCount = 5;
const char* DepthProvenanceName(DepthProvenance provenance);

struct DepthMap {
  cv::Mat depth;       // CV_32FC1 along the camera's optical axis; 0: no depth
  cv::Mat confidence;  // CV_32FC1 in [0, 1]
  // CV_8UC1 of DepthProvenance values. Empty: kEstimated wherever there is
  // depth, kNone elsewhere. A pixel with depth is never kNone or kNoSurface,
  // nor one without depth kEstimated, kFused or kCompleted: encoding makes it
  // so (a depth over kNoSurface is dropped, a kNone with depth is estimated).
  cv::Mat provenance;
};

// The provenance of pixel (r, c) of `map` (its rule above for an empty one).
DepthProvenance ProvenanceAt(const DepthMap& map, int r, int c);

// The 16-bit code of a depth within `range` (clamped into it): 1..65535, 0
// for a depth that is not positive and finite. And back: 0 for code 0.
uint16_t QuantiseDepth(float depth, const DepthRange& range);
float DequantiseDepth(uint16_t code, const DepthRange& range);

// The RGBA form. Depth and confidence CV_32FC1 of one size (`confidence`
// clamped into [0, 1]), provenance empty or CV_8UC1 of that size with values
// below kDepthProvenanceCount. INVALID_ARGUMENT for other types, sizes or
// values, or a bad range.
absl::StatusOr<std::string> EncodeDepthMap(const DepthMap& map, const DepthRange& range);

// Decodes a depth map file for an image of `width` x `height` pixels whose
// depth range is `range`, either form (the map's provenance is always set).
// DATA_LOSS names `source` for bytes that are no such PNG, do not decode, or
// hold a provenance that is none of DepthProvenance's; INVALID_ARGUMENT for
// another pixel size.
absl::StatusOr<DepthMap> DecodeDepthMap(absl::string_view bytes, int width, int height,
                                        const DepthRange& range, absl::string_view source);

// A map as shipping it would change it: encoded and decoded.
DepthMap QuantiseDepthMap(const DepthMap& map, const DepthRange& range);

// Reads, checks (ReadDepthMapFile) and decodes the depth map of an image.
absl::StatusOr<DepthMap> LoadDepthMap(const Scene& scene, const ReferenceImage& image);

// Encodes `map` into `depth_dir / DepthMapName(image.id)` (a temporary file
// renamed into place) and sets image.depth (byte size, SHA-256,
// `inputs_sha256`).
absl::Status WriteDepthMap(const std::filesystem::path& depth_dir, const DepthMap& map,
                           const std::string& inputs_sha256, ReferenceImage& image);

}  // namespace ibr

#endif  // IBR_SCENE_IO_DEPTH_IO_H_
