#include "runtime/stream/pose_publisher.h"

#include "runtime/error.h"
#include "runtime/stream/features.h"

namespace motus {

PosePublisher::PosePublisher(const PublisherSettings& s, std::vector<std::string> emotions, Mouth mouth)
    : queue_(s.queue),
      root_(s.root, kFeatureFps, s.root_time_constant),
      aligned_(s.smooth_hz, kFeatureFps),
      face_(s.seed),
      emotions_(std::move(emotions)),
      mouth_(std::move(mouth)) {}

void PosePublisher::publish(TimedPose&& tp) {
  root_.apply(tp.pose);
  aligned_.push(std::move(tp), [this](TimedPose&& out) { emit(out, mouth_ ? mouth_(out) : MouthState{}); });
}

void PosePublisher::publish(TimedPose& tp, const MouthState& mouth) {
  if (aligned_.cutoff_hz() != 0) throw RuntimeError("PosePublisher: a live pose cannot pass the aligned low-pass");
  root_.apply(tp.pose);
  emit(tp, mouth);
}

void PosePublisher::emit(TimedPose& tp, const MouthState& mouth) {
  static const std::string kNoEmotion;
  const int e = emotion_.load(std::memory_order_relaxed);
  tp.face = face_.face(tp.time, mouth, e >= 0 && e < static_cast<int>(emotions_.size()) ? emotions_[e] : kNoEmotion,
                       &tp.pose);
  for (PoseSink* s : sinks_) s->on_pose(tp);
  queue_.push(tp);
}

void PosePublisher::end() {
  aligned_.flush([this](TimedPose&& out) { emit(out, mouth_ ? mouth_(out) : MouthState{}); });
  for (PoseSink* s : sinks_) s->on_end();
  queue_.close();
}

}  // namespace motus
