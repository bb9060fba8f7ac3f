#pragma once
// The library never prints. Long work reports through a Reporter: an empty one is silent, and the command
// line passes one that draws a bar on stderr (viewer/apps).
#include <cstddef>
#include <functional>
#include <string>

namespace partface {

struct Reporter {
  // A stage's progress: steps done of total (0: unknown); the last call of a stage has done == total.
  std::function<void(const std::string& stage, std::size_t done, std::size_t total)> progress;
  // One line of news: a stage finished, a selection step, a warning.
  std::function<void(const std::string& line)> note;

  void say(const std::string& line) const {
    if (note) note(line);
  }
};

// printf into a std::string (for Reporter notes).
std::string format(const char* f, ...) __attribute__((format(printf, 1, 2)));

// One stage of a Reporter's progress, counted step by step; reports only when the percentage changes, and
// a last time when done (or destroyed).
class Progress {
 public:
  Progress(const Reporter& reporter, std::string stage, std::size_t total);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void step(std::size_t n = 1);
  void done();

 private:
  Reporter reporter_;  // a copy: a Progress never depends on its caller's Reporter living on
  std::string stage_;
  std::size_t total_;
  std::size_t count_ = 0;
  int last_percent_ = -1;
  bool finished_ = false;
};

}  // namespace partface
