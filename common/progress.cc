#include "common/progress.h"

#include <unistd.h>

#include <cstdio>
#include <utility>

namespace ibr {

Progress::Progress(std::string label)
    : label_(std::move(label)),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()) {}

void Progress::Update(int done, int total) {
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double fraction = total > 0 ? static_cast<double>(done) / total : 1.0;
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(fraction * kWidth);
    std::fprintf(stderr, "\r%s [%.*s%*s] %d/%d %.1fs", label_.c_str(), filled,
                 "==============================", kWidth - filled, "", done, total, seconds);
    if (done >= total) std::fputc('\n', stderr);
  } else {
    const int tenth = static_cast<int>(fraction * 10);
    if (tenth == last_tenth_ && done < total) return;
    last_tenth_ = tenth;
    std::fprintf(stderr, "%s: %d/%d (%.1fs)\n", label_.c_str(), done, total, seconds);
  }
  std::fflush(stderr);
}

}  // namespace ibr
