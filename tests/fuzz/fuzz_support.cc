#include "tests/fuzz/fuzz_support.h"

#include <glog/logging.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <opencv2/core.hpp>

#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "scene/io/colmap.h"
#include "scene/io/image_io.h"
#include "scene/scene.h"

namespace ibr::fuzz {
namespace fs = std::filesystem;

std::vector<std::string> SplitParts(absl::string_view data, int count) {
  std::vector<std::string> parts = absl::StrSplit(data, absl::MaxSplits(kPartSeparator, count - 1));
  parts.resize(count);
  return parts;
}

std::string JoinParts(const std::vector<std::string>& parts) {
  return absl::StrJoin(parts, kPartSeparator);
}

SceneManifest WriteTinyScene(const fs::path& dir, int images) {
  SceneManifest manifest;
  manifest.name = "tiny";
  manifest.cameras.push_back({CameraId(1), Intrinsics{30, 30, 16, 12, 32, 24}});
  cv::RNG rng(42);
  fs::create_directories(dir / kImagesDirName);
  for (int i = 0; i < images; ++i) {
    cv::Mat bgr(24, 32, CV_8UC3);
    rng.fill(bgr, cv::RNG::UNIFORM, 0, 255);
    ReferenceImage image;
    image.id = ImageId(static_cast<uint32_t>(i + 1));
    image.name = "img_" + std::to_string(i) + (i % 2 == 0 ? ".png" : ".jpg");
    image.camera_id = CameraId(1);
    image.cam_from_world.translation = Eigen::Vector3d(-0.5 * i, 0, 0);
    image.depth_range = {1.0, 10.0 + i};
    CHECK(WriteReferenceImage(dir / kImagesDirName, bgr, image).ok());
    manifest.images.push_back(image);
  }
  UpdateSceneDepthRange(manifest);
  CHECK(WriteManifest(dir, manifest).ok());
  return manifest;
}

void PutFile(const fs::path& path, absl::string_view data) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(data.data(), static_cast<std::streamsize>(data.size()));
  CHECK(out.good()) << path;
}

const fs::path& ScratchDir() {
  static const fs::path* dir = nullptr;
  if (dir != nullptr) return *dir;
  dir = [] {
    const fs::path base = fs::exists("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    std::string pattern = (base / "ibr-fuzz-XXXXXX").string();
    CHECK(mkdtemp(pattern.data()) != nullptr) << pattern;
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(*dir, ec);
    });
    return new fs::path(pattern);
  }();
  return *dir;
}

void FuzzColmapModel(absl::string_view data, const char* subdir, const char* const names[3]) {
  const std::filesystem::path dir = ScratchDir() / subdir;
  std::filesystem::create_directories(dir);
  const std::vector<std::string> parts = SplitParts(data, 3);
  for (int i = 0; i < 3; ++i) {
    if (i == 2 && parts[i].empty()) {
      std::filesystem::remove(dir / names[i]);  // points3D is optional
    } else {
      PutFile(dir / names[i], parts[i]);
    }
  }
  absl::StatusOr<ColmapModel> model = ReadColmapModel(dir);
  if (model.ok()) (void)ColmapPinholeCameras(*model);
}

}  // namespace ibr::fuzz
