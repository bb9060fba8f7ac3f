#pragma once
// Progress for long work: "[stage] 42% (21/50)" on one terminal line, or silence.
#include <cstddef>
#include <string>

namespace partface {

class Progress {
 public:
  // total == 0 means an unknown number of steps. quiet = true prints nothing.
  Progress(std::string stage, std::size_t total, bool quiet = false);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void step(std::size_t n = 1);
  void done();

 private:
  void print(bool final_line);
  std::string stage_;
  std::size_t total_;
  std::size_t count_ = 0;
  int last_percent_ = -1;
  bool quiet_;
  bool finished_ = false;
};

}  // namespace partface
