#include "runtime/stream/pose_publisher.h"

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
  aligned_.push(std::move(tp), [this](TimedPose&& out) { emit(std::move(out)); });
}

void PosePublisher::emit(TimedPose&& tp) {
  const MouthState mouth = mouth_ ? mouth_(tp) : MouthState{};
  const int e = emotion_.load(std::memory_order_relaxed);
  tp.face = face_.face(tp.time, mouth, e >= 0 && e < static_cast<int>(emotions_.size()) ? emotions_[e] : std::string(),
                       &tp.pose);
  for (PoseSink* s : sinks_) s->on_pose(tp);
  queue_.push(std::move(tp));
}

void PosePublisher::end() {
  aligned_.flush([this](TimedPose&& out) { emit(std::move(out)); });
  for (PoseSink* s : sinks_) s->on_end();
  queue_.close();
}

}  // namespace motus
