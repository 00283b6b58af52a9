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
  // The time left at the pace so far, once there is a pace.
  char left[32] = "";
  if (done > 0 && done < total) {
    std::snprintf(left, sizeof(left), ", about %.0fs left", seconds / done * (total - done));
  }
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(fraction * kWidth);
    std::fprintf(stderr, "\r%s [%.*s%*s] %d/%d %.1fs%s\033[K", label_.c_str(), filled,
                 "==============================", kWidth - filled, "", done, total, seconds,
                 left);
    if (done >= total) std::fputc('\n', stderr);
  } else {
    const int tenth = static_cast<int>(fraction * 10);
    if (tenth == last_tenth_ && done < total) return;
    last_tenth_ = tenth;
    std::fprintf(stderr, "%s: %d/%d (%.1fs%s)\n", label_.c_str(), done, total, seconds, left);
  }
  std::fflush(stderr);
}

}  // namespace ibr
