#include "partface/base/progress.hpp"

#include <cstdarg>
#include <cstdio>
#include <vector>

namespace partface {

std::string format(const char* f, ...) {
  va_list ap;
  va_start(ap, f);
  va_list copy;
  va_copy(copy, ap);
  const int n = std::vsnprintf(nullptr, 0, f, copy);
  va_end(copy);
  std::vector<char> buf(static_cast<std::size_t>(n > 0 ? n : 0) + 1);
  std::vsnprintf(buf.data(), buf.size(), f, ap);
  va_end(ap);
  return std::string(buf.data());
}

Progress::Progress(const Reporter& reporter, std::string stage, std::size_t total)
    : reporter_(reporter), stage_(std::move(stage)), total_(total) {
  if (reporter_.progress && total_ > 0) {
    last_percent_ = 0;
    reporter_.progress(stage_, 0, total_);
  }
}

Progress::~Progress() {
  done();
}

void Progress::step(std::size_t n) {
  count_ += n;
  if (!reporter_.progress || total_ == 0 || count_ >= total_) return;  // the last report is done()'s
  const int percent = static_cast<int>(100.0 * static_cast<double>(count_) / static_cast<double>(total_));
  if (percent == last_percent_) return;
  last_percent_ = percent;
  reporter_.progress(stage_, count_, total_);
}

void Progress::done() {
  if (finished_) return;
  finished_ = true;
  if (total_ > 0) count_ = total_;
  if (reporter_.progress) reporter_.progress(stage_, count_, total_ > 0 ? total_ : count_);
}

}  // namespace partface
