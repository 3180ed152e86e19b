// The live model thread: takes one window at a time from the motion tick and runs it on the
// WindowModel, so the tick never waits for the model. One job in flight, one result waiting:
// the tick submits only when the worker is idle (it keeps its own "busy" flag) and takes the
// result when it looks. A window that throws comes back empty (logged), like a late one that
// never arrives.
#pragma once
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "runtime/stream/scheduler_model.h"

namespace motus {

class ModelWorker {
 public:
  struct Job {
    int64_t k = 0;  // the window's index in the plan
    std::vector<float> features, known;
    std::vector<uint8_t> mask;
    WindowRequest req;  // its pointers are set to the vectors above by the worker
    SamplerSettings sampler;
  };
  struct Result {
    int64_t k = 0;
    std::vector<float> rep;  // empty when the window failed
    double seconds = 0;      // wall time inside the model
  };

  explicit ModelWorker(WindowModel& model) : model_(model) {}
  ~ModelWorker();  // stops and joins the thread; a window in flight finishes first
  ModelWorker(const ModelWorker&) = delete;
  ModelWorker& operator=(const ModelWorker&) = delete;

  void start();
  // Replaces any job not yet picked up.
  void submit(Job&& job);
  // The finished window, if one is waiting.
  std::optional<Result> take();

 private:
  void main();

  WindowModel& model_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::optional<Job> job_;
  std::optional<Result> result_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace motus
