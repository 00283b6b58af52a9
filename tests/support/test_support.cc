#include "tests/support/test_support.h"

#include <signal.h>
#include <stdlib.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include <array>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include <glog/logging.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "common/fs.h"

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

SceneManifest WriteTinyScene(const fs::path& dir, int num_images) {
  SceneManifest manifest;
  manifest.name = "tiny";
  manifest.cameras.push_back({CameraId(1), Intrinsics{30, 30, 16, 12, 32, 24}});
  std::mt19937 rng(42);
  fs::create_directories(dir / kImagesDirName);
  for (int i = 0; i < num_images; ++i) {
    cv::Mat bgr(24, 32, CV_8UC3);
    cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
    ReferenceImage image;
    image.id = ImageId(static_cast<uint32_t>(i + 1));
    image.name = "img_" + std::to_string(i) + ".png";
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

CommandResult RunCommand(const std::string& command) {
  CommandResult result;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  CHECK(pipe != nullptr) << command;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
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

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const fs::path& log)
    : log_(log) {
  // Everything the child needs is built before fork: the test process has
  // gRPC threads, and only async-signal-safe calls are safe after fork.
  std::vector<char*> args;
  for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
  args.push_back(nullptr);
  const std::string log_path = log.string();
  const pid_t parent = getpid();
  pid_ = fork();
  CHECK_GE(pid_, 0) << "fork failed";
  if (pid_ == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    const int fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    execv(args[0], args.data());
    _exit(127);
  }
}

ChildProcess::~ChildProcess() {
  if (running()) {
    Signal(SIGKILL);
    Wait(10);
  }
}

void ChildProcess::Signal(int signal) {
  if (pid_ > 0 && status_ < 0) kill(pid_, signal);
}

bool ChildProcess::running() {
  if (status_ >= 0) return false;
  int status = 0;
  if (waitpid(pid_, &status, WNOHANG) == pid_) {
    status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return false;
  }
  return true;
}

int ChildProcess::Wait(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (running() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return status_;
}

std::string ChildProcess::log() const {
  std::ifstream in(log_);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string WaitForFile(const fs::path& path, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    if (!text.str().empty()) return text.str();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return "";
}

}  // namespace ibr::testing
