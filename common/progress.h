#ifndef IBR_COMMON_PROGRESS_H_
#define IBR_COMMON_PROGRESS_H_

#include <chrono>
#include <string>

namespace ibr {

// Progress of a long command on stderr: a bar redrawn in place on a terminal,
// one line per tenth otherwise (so logs stay readable); each with the time
// taken and, at the pace so far, the time left.
class Progress {
 public:
  explicit Progress(std::string label);
  void Update(int done, int total);

 private:
  std::string label_;
  bool tty_;
  int last_tenth_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace ibr

#endif  // IBR_COMMON_PROGRESS_H_
