// The capture side of a live stream: the host's audio thread pushes samples at any rate into
// lock-free rings (never a lock, an allocation or a wait), and the motion tick thread drains
// them as clean 16 kHz audio, each sample with the motus-clock time it was captured at.
// Audio at the host's own rate is resampled on the tick thread, not the host's; the filter's
// tail is flushed when the input ends.
#pragma once
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "runtime/ring_buffer.h"
#include "runtime/stream/resample.h"
#include "runtime/stream/sample_guard.h"
#include "runtime/stream/slot_ring.h"

namespace motus {

class LiveCapture {
 public:
  // Rings for `ring_seconds` of audio at 16 kHz, and as long at up to 48 kHz for the raw path.
  explicit LiveCapture(size_t ring_seconds);

  // --- Producer (one host thread).
  // Returns how many of the n samples were queued; the rest did not fit and are counted in
  // dropped(). From the first push at a rate other than 16 kHz on, every push goes through the
  // raw path, so order is kept if a host mixes rates. Throws InputError for a rate outside
  // Resampler's range. Pushes after finish() are ignored.
  size_t push(const float* samples, size_t n, double capture_time, int sample_rate);
  // End of input: everything pushed before it will still be drained.
  void finish() { input_done_.store(true, std::memory_order_release); }

  // --- Consumer (the tick thread).
  // Cleaned 16 kHz samples, in order, with the capture time of the last one.
  using Sink = std::function<void(float* samples, size_t n, double capture_end)>;
  // Hands every sample queued so far to `sink`. Returns true once: on the call that drained the
  // last sample after finish() (the stream's input is complete from then on).
  bool drain(const Sink& sink);
  // Whether any audio has arrived yet (sample_time() is a guess before it has).
  bool started() const { return !anchors_.empty(); }
  // 16 kHz samples handed out so far.
  int64_t consumed() const { return consumed_; }
  // Motus-clock capture time of 16 kHz sample `s`, from the push it came in.
  double sample_time(int64_t s) const;
  // sample_time() will not be asked about samples before `s` again.
  void forget_before(int64_t s);

  // --- Any thread.
  size_t capacity_samples() const { return ring_.capacity(); }
  uint64_t dropped() const;
  SampleGuardCounts guarded() const;

 private:
  struct Anchor {
    int64_t sample;
    double time;
  };
  struct RawChunk {
    int rate;
    uint32_t count;
    double time;
  };
  void clean(float* samples, size_t k);
  void emit(float* samples, size_t k, const Sink& sink);
  void drain_raw(bool done, const Sink& sink);

  // 16 kHz input: samples and, per push, where it starts and when it was captured.
  SpscRing<float> ring_;
  SpscRing<Anchor> anchors_ring_;
  int64_t produced_ = 0;  // producer only
  std::atomic<bool> input_done_{false};
  // The host's own rate: samples, and per push its rate, length and capture time.
  SpscRing<float> raw_ring_;
  SpscRing<RawChunk> raw_chunks_;
  bool raw_mode_ = false;  // producer only
  std::atomic<uint64_t> raw_dropped_{0};

  // Consumer state.
  std::vector<float> scratch_, raw_scratch_, resampled_;
  RateFollower rate_;
  bool ended_ = false;
  SlotRing<Anchor> anchors_{4096};  // pushes not yet forgotten
  int64_t consumed_ = 0;
  std::atomic<uint64_t> nonfinite_{0}, clipped_{0};
};

}  // namespace motus
