#include "tests/support/test_support.h"

#include <glog/logging.h>
#include <netinet/in.h>
#include <stdlib.h>
#include <sys/socket.h>

#include <array>
#include <cstdio>

#include "common/fs.h"
#include "common/sha256.h"

namespace ibr::testing {
namespace fs = std::filesystem;

TempDir::TempDir() {
  std::string pattern = (fs::temp_directory_path() / "ibr-test-XXXXXX").string();
  CHECK(mkdtemp(pattern.data()) != nullptr);
  path_ = pattern;
}

TempDir::~TempDir() {
  std::error_code ignored;
  fs::remove_all(path_, ignored);
}

SceneManifest TinyManifest(int num_images) {
  SceneManifest manifest;
  manifest.name = "tiny";
  manifest.cameras.push_back({CameraId(1), Intrinsics{30, 30, 16, 12, 32, 24}});
  for (int i = 0; i < num_images; ++i) {
    ReferenceImage image;
    image.id = ImageId(static_cast<uint32_t>(i + 1));
    image.name = "img_" + std::to_string(i) + ".png";
    image.camera_id = CameraId(1);
    image.cam_from_world.translation = Eigen::Vector3d(-0.5 * i, 0, 0);
    image.depth_range = {1.0, 10.0 + i};
    image.byte_size = image.name.size();
    image.sha256 = Sha256Hex(image.name);
    manifest.images.push_back(image);
  }
  UpdateSceneDepthRange(manifest);
  return manifest;
}

CommandResult RunCommand(const std::string& command) {
  CommandResult result;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  CHECK(pipe != nullptr) << command;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

int ConnectToLoopback(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  CHECK_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  CHECK_EQ(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0) << "127.0.0.1:" << port;
  return fd;
}

std::string IbrBinary() {
  const char* binary = std::getenv("IBR_BINARY");
  CHECK(binary != nullptr) << "IBR_BINARY is not set; run the test through ctest";
  return binary;
}

void ReplaceInFile(const fs::path& path, const std::string& from, const std::string& to) {
  auto text = ReadFile(path);
  CHECK(text.ok()) << text.status();
  const size_t at = text->find(from);
  CHECK_NE(at, std::string::npos) << "'" << from << "' not in " << path;
  text->replace(at, from.size(), to);
  CHECK(WriteFileAtomic(path, *text).ok());
}

}  // namespace ibr::testing
