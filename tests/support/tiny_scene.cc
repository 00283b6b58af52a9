#include "tests/support/tiny_scene.h"

#include <glog/logging.h>

#include <opencv2/core.hpp>

#include "scene/io/depth_io.h"
#include "scene/io/image_io.h"
#include "tests/support/test_support.h"

namespace ibr::testing {
namespace fs = std::filesystem;

SceneManifest WriteTinyScene(const fs::path& dir, int num_images) {
  SceneManifest manifest = TinyManifest(num_images);
  const Intrinsics& k = manifest.cameras[0].intrinsics;
  fs::create_directories(dir / kImagesDirName);
  for (ReferenceImage& image : manifest.images) {
    cv::Mat bgr(k.height, k.width, CV_8UC3);
    cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
    CHECK(WriteReferenceImage(dir / kImagesDirName, bgr, image).ok());
  }
  CHECK(WriteManifest(dir, manifest).ok());
  return manifest;
}

SceneManifest WriteTinyDepthMaps(const fs::path& dir, SceneManifest manifest) {
  const Intrinsics& k = manifest.cameras[0].intrinsics;
  for (ReferenceImage& image : manifest.images) {
    const DepthMap map{cv::Mat(k.height, k.width, CV_32FC1, cv::Scalar(2.0f)),
                       cv::Mat(k.height, k.width, CV_32FC1, cv::Scalar(0.5f)), {}};
    CHECK(WriteDepthMap(dir / kDepthDirName, map, std::string(64, 'a'), image).ok());
  }
  CHECK(WriteManifest(dir, manifest).ok());
  return manifest;
}

}  // namespace ibr::testing
