// A tiny scene on disk, for tests of the layers that read images (scene/io,
// the peer, the commands): this library links scene/io and so OpenCV.
#ifndef IBR_TESTS_SUPPORT_TINY_SCENE_H_
#define IBR_TESTS_SUPPORT_TINY_SCENE_H_

#include <filesystem>

#include "scene/scene.h"

namespace ibr::testing {

// Writes TinyManifest(num_images) as a valid scene: a random-noise PNG of
// 32x24 pixels for every image, and the manifest with the files' hashes and
// sizes. Returns the manifest written.
SceneManifest WriteTinyScene(const std::filesystem::path& dir, int num_images);

// Adds a depth map (depth 2 everywhere, confidence 0.5) for every image of a
// tiny scene and rewrites its manifest. Returns the manifest.
SceneManifest WriteTinyDepthMaps(const std::filesystem::path& dir, SceneManifest manifest);

}  // namespace ibr::testing

#endif  // IBR_TESTS_SUPPORT_TINY_SCENE_H_
