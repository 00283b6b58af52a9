#ifndef IBR_COMMON_PROCESS_H_
#define IBR_COMMON_PROCESS_H_

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace ibr {

// A child process (an `ibr` server in a benchmark or a test), with its stdout and
// stderr in a log file. It is killed with SIGKILL when this object goes, and
// when the test process dies (PR_SET_PDEATHSIG), so no server outlives its parent.
class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& argv, const std::filesystem::path& log);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  void Signal(int signal);
  // Waits up to `timeout_s` for the process to end; its exit code (128 + signal
  // if a signal ended it), or -1 if it is still running.
  int Wait(double timeout_s);
  bool running();
  int pid() const { return pid_; }
  std::string log() const;  // what it wrote so far

 private:
  int pid_ = -1;
  int status_ = -1;
  std::filesystem::path log_;
};

// Polls for a file to exist and be non-empty; its contents, or "" after the timeout.
std::string WaitForFile(const std::filesystem::path& path, double timeout_s);

// An `ibr` server (tracker or peer) as a child process: runs `argv` with
// `--port-file DIR/NAME.port` appended, its log in DIR/NAME.log, and waits up
// to `timeout_s` for the port it bound. UNAVAILABLE with the log otherwise.
struct ServerProcess {
  std::unique_ptr<ChildProcess> process;
  int port = 0;
};
absl::StatusOr<ServerProcess> StartServerProcess(std::vector<std::string> argv,
                                                 const std::filesystem::path& dir,
                                                 const std::string& name, double timeout_s = 30);

}  // namespace ibr

#endif  // IBR_COMMON_PROCESS_H_
