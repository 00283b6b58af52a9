#ifndef IBR_COMMON_PROCESS_H_
#define IBR_COMMON_PROCESS_H_

#include <sys/types.h>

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
  // `env`: the child's whole environment ("NAME=value" each, as EnvironmentWith
  // makes it); empty: this process's.
  ChildProcess(const std::vector<std::string>& argv, const std::filesystem::path& log,
               const std::vector<std::string>& env = {});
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

// This process's environment with `set` ("NAME=value" each) in it, replacing
// any variable of the same name, and the variables named in `unset` out of it.
std::vector<std::string> EnvironmentWith(const std::vector<std::string>& set,
                                         const std::vector<std::string>& unset = {});

// `count` processes that each keep a core busy (a loop reading the clock) for
// at most `max_seconds` and then exit 0 on their own, so that none outlives
// a parent that could not stop it; they are killed (SIGKILL) and reaped when
// this object goes, and killed when the thread that made them ends
// (PR_SET_PDEATHSIG). What a benchmark measures contention against.
class BusyProcesses {
 public:
  BusyProcesses(int count, double max_seconds);
  ~BusyProcesses();
  BusyProcesses(const BusyProcesses&) = delete;
  BusyProcesses& operator=(const BusyProcesses&) = delete;

  // Whether every one of them is still spinning: none has reached its bound,
  // exited or been killed.
  bool all_running();
  // Waits for each to end by itself; false if one had not after `timeout_s`.
  bool WaitAll(double timeout_s);
  int count() const { return static_cast<int>(pids_.size()); }

 private:
  std::vector<pid_t> pids_;
  std::vector<bool> ended_;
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
