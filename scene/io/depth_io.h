#ifndef IBR_SCENE_IO_DEPTH_IO_H_
#define IBR_SCENE_IO_DEPTH_IO_H_

#include <filesystem>
#include <string>

#include <opencv2/core/mat.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "scene/manifest.h"
#include "scene/scene.h"

namespace ibr {

// Depth map files (DEPTH_ENCODING_PNG_INVERSE16_CONFIDENCE8, scene.proto): an
// 8-bit RGB PNG whose red and green bytes hold inverse depth quantised to 16
// bits over the image's depth range and whose blue byte holds the confidence.
// Inverse depth, because a pixel's parallax is linear in it: one step is the
// same fraction of a pixel everywhere in the range (for a 640x480 view with a
// range of 1 to 10 units, a step is 1.4e-4 of the depth at the far end and
// less nearer). Eight bits of confidence are more than rendering uses
// (a weight).

struct DepthMap {
  cv::Mat depth;       // CV_32FC1 along the camera's optical axis; 0: no depth
  cv::Mat confidence;  // CV_32FC1 in [0, 1]
};

// The 16-bit code of a depth within `range` (clamped into it): 1..65535, 0
// for a depth that is not positive and finite. And back: 0 for code 0.
uint16_t QuantiseDepth(float depth, const DepthRange& range);
float DequantiseDepth(uint16_t code, const DepthRange& range);

// Both maps CV_32FC1 of one size (`confidence` clamped into [0, 1]).
// INVALID_ARGUMENT for other types or sizes, or a bad range.
absl::StatusOr<std::string> EncodeDepthMap(const DepthMap& map, const DepthRange& range);

// Decodes a depth map file for an image of `width` x `height` pixels whose
// depth range is `range`. DATA_LOSS names `source` for bytes that are no such
// PNG or do not decode; INVALID_ARGUMENT for another pixel size.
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
