// The live model thread: takes one window at a time from the motion tick and runs it on the
// WindowModel, so the tick never waits for the model. One window in flight: the tick fills the
// job's buffers while the worker is idle, submits, and later takes the result, whose motion
// stays in the worker's output buffer until the next submit. Every buffer is sized for one
// window at construction, and the model writes into them (generate_into), so a window costs
// no allocation. A window that throws comes back failed (logged), like a late one that never
// arrives.
#pragma once
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "runtime/stream/scheduler_model.h"

namespace motus {

class ModelWorker {
 public:
  struct Job {
    int64_t k = 0;                // the window's index in the plan
    std::vector<float> features;  // frames x kFeatureDim
    std::vector<float> known;     // frames x rep_dim, the clamped context first
    std::vector<uint8_t> mask;    // frames: 1 where known
    WindowRequest req;            // frames, style and seed; its pointers are set to the buffers above
    ExemplarCursor cursor;        // retrieval's place in the capture, carried from window to window
    SamplerSettings sampler;
  };
  struct Result {
    int64_t k = 0;
    bool ok = false;               // false when the window failed
    const float* rep = nullptr;    // frames x rep_dim, valid until the next submit()
    double seconds = 0;            // wall time inside the model
  };

  // Buffers for windows of `frames` frames.
  ModelWorker(WindowModel& model, int frames);
  ~ModelWorker();  // stops and joins the thread; a window in flight finishes first
  ModelWorker(const ModelWorker&) = delete;
  ModelWorker& operator=(const ModelWorker&) = delete;

  // Before start(): the model's time per window on this machine, seconds. Runs `runs` windows
  // of `features` (frames x kFeatureDim; free generation, no context) and returns the median
  // of all but the first, which pays for first-touch page faults.
  double measure(const float* features, uint64_t seed, const SamplerSettings& sampler, int runs);
  void start();
  // The next window's buffers: the tick's to fill while nothing is submitted and not taken.
  Job& job() { return job_; }
  // Runs job() on the worker thread.
  void submit();
  // The submitted window, once it has finished: true and `out` set, then the worker is idle.
  bool take(Result& out);

 private:
  void main();
  void run();  // job_ -> out_, result_

  WindowModel& model_;
  Job job_;
  std::vector<float> out_;
  Result result_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool pending_ = false, done_ = false, stop_ = false;
  std::thread thread_;
};

}  // namespace motus
