// Where every pose of a stream goes out, in both modes and for every consumer (sinks, the poll
// queue): the root policy, then (offline) the low-pass with its lag taken out, then the face,
// then the sinks in the order they were added, then the queue. Live smooths earlier, on the
// model's track inside the scheduler, so its publisher runs no filter. Called on one thread
// (the one that generates or ticks); set_emotion() and the queue are safe from any thread.
// Publishing a pose allocates nothing (the live tick's steady state) unless a sink does.
#pragma once
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "runtime/stream/face_animator.h"
#include "runtime/stream/pose_smoother.h"
#include "runtime/stream/pose_stream.h"
#include "runtime/stream/root_policy.h"

namespace motus {

struct PublisherSettings {
  RootPolicy root = RootPolicy::kPinned;
  double root_time_constant = kPinnedRootSeconds;
  double smooth_hz = 0;             // the aligned low-pass run here (0 = none)
  size_t queue = 256;               // poses held for polling
  uint64_t seed = 0;                // the blinks' randomness
};

class PosePublisher {
 public:
  // The mouth a pose shows, asked once per pose as it goes out (offline from its frame's own
  // speech, live from the newest speech heard).
  using Mouth = std::function<MouthState(const TimedPose&)>;
  PosePublisher(const PublisherSettings& settings, std::vector<std::string> emotions, Mouth mouth);

  void add_sink(PoseSink* sink) { sinks_.push_back(sink); }
  // The emotion the face shows from the next pose on (an index into the model's table).
  void set_emotion(int e) { emotion_.store(e, std::memory_order_relaxed); }

  // Offline: the mouth comes from the Mouth callback as each pose leaves the low-pass.
  void publish(TimedPose&& tp);
  // Live (no low-pass here): the tick brings the mouth with the pose. `tp` stays the caller's,
  // so its storage is reused frame after frame; sinks and the queue copy what they keep.
  void publish(TimedPose& tp, const MouthState& mouth);
  // End of the stream: flushes the filter's held frames, then ends the sinks and the queue.
  void end();

  PoseQueue& queue() { return queue_; }
  const PoseQueue& queue() const { return queue_; }
  // The lag the offline low-pass leaves after its advance, seconds (0 without one).
  double residual_lag_seconds() const { return aligned_.residual_lag_seconds(); }

 private:
  void emit(TimedPose& tp, const MouthState& mouth);

  std::vector<PoseSink*> sinks_;
  PoseQueue queue_;
  RootFilter root_;
  AlignedPoseSmoother aligned_;
  FaceAnimator face_;
  std::vector<std::string> emotions_;
  Mouth mouth_;
  std::atomic<int> emotion_{0};
};

}  // namespace motus
