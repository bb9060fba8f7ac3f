#include "partface/core/progress.hpp"

#include <unistd.h>
#include <cstdio>

namespace partface {

Progress::Progress(std::string stage, std::size_t total, bool quiet)
    : stage_(std::move(stage)), total_(total), quiet_(quiet) {
  print(false);
}

Progress::~Progress() {
  done();
}

void Progress::step(std::size_t n) {
  count_ += n;
  print(false);
}

void Progress::done() {
  if (finished_) return;
  finished_ = true;
  if (total_ > 0) count_ = total_;
  print(true);
}

void Progress::print(bool final_line) {
  if (quiet_) return;
  const bool tty = isatty(fileno(stderr));
  if (total_ == 0) {
    if (final_line) std::fprintf(stderr, "[%s] done (%zu)\n", stage_.c_str(), count_);
    return;
  }
  const int percent = static_cast<int>(100.0 * static_cast<double>(count_) / static_cast<double>(total_));
  if (percent == last_percent_ && (!final_line || !tty)) return;  // nothing new to say
  // On a pipe, print only every 10% so logs stay short.
  if (!tty && !final_line && percent / 10 == last_percent_ / 10 && last_percent_ >= 0) return;
  last_percent_ = percent;
  if (tty) {
    constexpr int kWidth = 30;
    const int filled = percent * kWidth / 100;
    std::fprintf(stderr, "\r[%s] %3d%% |%.*s%*s| %zu/%zu", stage_.c_str(), percent, filled,
                 "##############################", kWidth - filled, "", count_, total_);
    if (final_line) std::fprintf(stderr, "\n");
  } else {
    std::fprintf(stderr, "[%s] %3d%% (%zu/%zu)\n", stage_.c_str(), percent, count_, total_);
  }
  std::fflush(stderr);
}

}  // namespace partface
