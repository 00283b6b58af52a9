#ifndef IBR_TESTS_SUPPORT_TEST_SUPPORT_H_
#define IBR_TESTS_SUPPORT_TEST_SUPPORT_H_

#include <filesystem>
#include <string>

#include <Eigen/Core>
#include <gmock/gmock.h>

#include "absl/status/status.h"
#include "scene/scene.h"

namespace ibr::testing {

// A fresh directory under the system temp dir, removed with its contents.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Writes a small valid scene: `num_images` random-noise PNGs of 32x24 pixels on
// a line of cameras looking along +z. Returns its manifest.
SceneManifest WriteTinyScene(const std::filesystem::path& dir, int num_images);

// Adds a depth map (depth 2 everywhere, confidence 0.5) for every image of a
// tiny scene and rewrites its manifest. Returns the manifest.
SceneManifest WriteTinyDepthMaps(const std::filesystem::path& dir, SceneManifest manifest);

// Runs a shell command; returns its exit status and its stdout and stderr together.
struct CommandResult {
  int exit_code = -1;
  std::string output;
};
CommandResult RunCommand(const std::string& command);

// The `ibr` binary under test (set by CTest in IBR_BINARY).
std::string IbrBinary();

// Replaces the first occurrence of `from` in a file with `to`.
void ReplaceInFile(const std::filesystem::path& path, const std::string& from,
                   const std::string& to);

MATCHER_P2(EigenNear, expected, tolerance, "") {
  return (arg - expected).norm() <= tolerance;
}

MATCHER(IsOk, "") { return arg.ok(); }

// Status with the code and a message containing `substring`.
MATCHER_P2(StatusIs, code, substring,
           std::string("has code ") + absl::StatusCodeToString(code) + " and a message with '" +
               substring + "'") {
  const absl::Status& status = arg;
  *result_listener << "status is " << status;
  return status.code() == code && status.message().find(substring) != std::string::npos;
}

}  // namespace ibr::testing

#endif  // IBR_TESTS_SUPPORT_TEST_SUPPORT_H_
