#include "common/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <ctime>
#include <fstream>
#include <sstream>
#include <thread>

#include <glog/logging.h>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

// Whether `entry` ("NAME=value") is the variable `name`.
bool IsVariable(const std::string& entry, const std::string& name) {
  return entry.size() > name.size() && entry.compare(0, name.size(), name) == 0 &&
         entry[name.size()] == '=';
}

// CLOCK_MONOTONIC in nanoseconds; async-signal-safe (clock_gettime is).
int64_t MonotonicNs() {
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<int64_t>(now.tv_sec) * 1000000000 + now.tv_nsec;
}

}  // namespace

std::vector<std::string> EnvironmentWith(const std::vector<std::string>& set,
                                         const std::vector<std::string>& unset) {
  std::vector<std::string> names = unset;
  for (const std::string& entry : set) names.push_back(entry.substr(0, entry.find('=')));
  std::vector<std::string> env;
  for (char** entry = environ; *entry != nullptr; ++entry) {
    const std::string text = *entry;
    if (std::none_of(names.begin(), names.end(),
                     [&](const std::string& name) { return IsVariable(text, name); })) {
      env.push_back(text);
    }
  }
  env.insert(env.end(), set.begin(), set.end());
  return env;
}

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const fs::path& log,
                           const std::vector<std::string>& env)
    : log_(log) {
  // Everything the child needs is built before fork: the test process has
  // gRPC threads, and only async-signal-safe calls are safe after fork.
  std::vector<char*> args;
  for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
  args.push_back(nullptr);
  std::vector<char*> envp;
  for (const std::string& entry : env) envp.push_back(const_cast<char*>(entry.c_str()));
  envp.push_back(nullptr);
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
    if (env.empty()) {
      execv(args[0], args.data());
    } else {
      execve(args[0], args.data(), envp.data());
    }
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

BusyProcesses::BusyProcesses(int count, double max_seconds) {
  const pid_t parent = getpid();
  const int64_t deadline_ns = MonotonicNs() + static_cast<int64_t>(max_seconds * 1e9);
  for (int i = 0; i < count; ++i) {
    const pid_t pid = fork();
    CHECK_GE(pid, 0) << "fork failed";
    if (pid == 0) {
      // Only async-signal-safe calls here: the parent may have threads.
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);
      while (MonotonicNs() < deadline_ns) {
      }
      _exit(0);
    }
    pids_.push_back(pid);
    ended_.push_back(false);
  }
}

BusyProcesses::~BusyProcesses() {
  for (size_t i = 0; i < pids_.size(); ++i) {
    if (ended_[i]) continue;
    kill(pids_[i], SIGKILL);
    waitpid(pids_[i], nullptr, 0);
  }
}

bool BusyProcesses::all_running() {
  bool all = true;
  for (size_t i = 0; i < pids_.size(); ++i) {
    if (!ended_[i] && waitpid(pids_[i], nullptr, WNOHANG) == pids_[i]) ended_[i] = true;
    all = all && !ended_[i];
  }
  return all;
}

bool BusyProcesses::WaitAll(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    all_running();
    if (std::all_of(ended_.begin(), ended_.end(), [](bool ended) { return ended; })) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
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

absl::StatusOr<ServerProcess> StartServerProcess(std::vector<std::string> argv, const fs::path& dir,
                                                 const std::string& name, double timeout_s) {
  const fs::path port_file = dir / (name + ".port");
  std::error_code error;
  fs::remove(port_file, error);
  argv.push_back("--port-file");
  argv.push_back(port_file.string());
  ServerProcess server;
  server.process = std::make_unique<ChildProcess>(argv, dir / (name + ".log"));
  const std::string port = WaitForFile(port_file, timeout_s);
  if (port.empty() || !absl::SimpleAtoi(absl::StripAsciiWhitespace(port), &server.port)) {
    return absl::UnavailableError(
        absl::StrCat(name, " did not start; its log: ", server.process->log()));
  }
  return server;
}

}  // namespace ibr
