// What every test may use, with no image codec behind it (the tracker's tests
// link this and no OpenCV): a temporary directory, a tiny scene's manifest,
// shell commands and the `ibr` binary, and gMock matchers for Eigen values and
// absl::Status.
#ifndef IBR_TESTS_SUPPORT_TEST_SUPPORT_H_
#define IBR_TESTS_SUPPORT_TEST_SUPPORT_H_

#include <gmock/gmock.h>

#include <Eigen/Core>
#include <filesystem>
#include <string>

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

// The manifest of a tiny scene, valid but with no files behind it: one camera
// of 32x24 pixels and `num_images` PNG references img_0.png, img_1.png, ... on
// a line of cameras looking along +z. Each image's hash and size stand for a
// file that does not exist; WriteTinyScene (tests/support/tiny_scene.h) writes
// the files and the real ones.
SceneManifest TinyManifest(int num_images);

// Runs a shell command; returns its exit status and its stdout and stderr together.
struct CommandResult {
  int exit_code = -1;
  std::string output;
};
CommandResult RunCommand(const std::string& command);

// The `ibr` binary under test (set by CTest in IBR_BINARY).
std::string IbrBinary();

// A TCP socket connected to 127.0.0.1:`port` (CHECKs that it connects; the
// caller closes it). The kernel completes the connection from the listener's
// backlog whether or not the server accepts it.
int ConnectToLoopback(int port);

// Replaces the first occurrence of `from` in a file with `to`.
void ReplaceInFile(const std::filesystem::path& path, const std::string& from,
                   const std::string& to);

MATCHER_P2(EigenNear, expected, tolerance, "") { return (arg - expected).norm() <= tolerance; }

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
