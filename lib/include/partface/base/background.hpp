#pragma once
// Work run on a thread of its own beside the caller's (a pipeline's stages), drawing nothing while it runs:
// its progress is recorded, and whoever waits for the result draws it through their own Reporter meanwhile,
// so two bars never share the terminal and every piece of work shows that it finished.
#include <chrono>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "partface/base/progress.hpp"

namespace partface {

template <class T>
class Background {
 public:
  // Starts f(recorder) now; the recorder's stages show as "work: stage".
  Background(std::string work, std::function<T(const Reporter&)> f) : work_(std::move(work)) {
    Reporter r;
    r.progress = [s = state_, w = work_](const std::string& stage, std::size_t done, std::size_t total) {
      std::lock_guard<std::mutex> lock(s->m);
      s->stage = w + ": " + stage;
      s->done = done;
      s->total = total;
      s->any = true;
    };
    future_ = std::async(std::launch::async, [f = std::move(f), r = std::move(r), s = state_] {
      const auto t0 = std::chrono::steady_clock::now();
      struct Timer {  // the wall time, also when f throws
        std::chrono::steady_clock::time_point t0;
        std::shared_ptr<State> s;
        ~Timer() {
          std::lock_guard<std::mutex> lock(s->m);
          s->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        }
      } timer{t0, s};
      return f(r);
    });
  }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;
  // Waits for the work at destruction (std::async's future), so a pipeline that throws never leaves it
  // running on the state it reads.
  ~Background() = default;

  // The result (once: it is moved out), drawing the recorded progress through `terminal` until then (nothing
  // when it is silent); rethrows what the work threw, after closing a bar left open with an empty note.
  T wait(const Reporter& terminal) {
    std::string drawn_stage;
    std::size_t drawn = 0;
    bool open = false;  // a bar drawn and not finished
    const auto draw = [&] {
      std::unique_lock<std::mutex> lock(state_->m);
      if (!state_->any || !terminal.progress ||
          (open && state_->stage == drawn_stage && state_->done == drawn))
        return;
      const std::string stage = state_->stage;
      const std::size_t done = state_->done, total = state_->total;
      lock.unlock();
      terminal.progress(stage, done, total);
      drawn_stage = stage;
      drawn = done;
      open = done < total;
    };
    while (future_.wait_for(std::chrono::milliseconds(250)) != std::future_status::ready) draw();
    draw();
    try {
      return future_.get();
    } catch (...) {
      if (open) terminal.say("");  // the error's line starts on a line of its own
      throw;
    }
  }

  // The work's wall time (0 until it has finished).
  double seconds() const {
    std::lock_guard<std::mutex> lock(state_->m);
    return state_->seconds;
  }

 private:
  struct State {
    std::mutex m;
    std::string stage;
    std::size_t done = 0, total = 0;
    bool any = false;
    double seconds = 0;
  };
  std::string work_;
  std::shared_ptr<State> state_ = std::make_shared<State>();
  std::future<T> future_;
};

}  // namespace partface
