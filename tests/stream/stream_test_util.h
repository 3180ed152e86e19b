// Shared helpers for the scheduler tests: the tiny random-weight model (exported with
// `python -m motus_train.export --random --size tiny` into tests/data; random weights are
// fine here, the tests check scheduling, not gesture quality) and pose metrics.
#pragma once
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "runtime/clock.h"
#include "runtime/model/model.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/pose_stream.h"
#include "runtime/stream/scheduler_model.h"

namespace motus::test {

inline std::string tiny_model_path() { return std::string(MOTUS_TEST_DATA) + "/stream_tiny_random.safetensors"; }
inline std::string sample_speech() { return std::string(MOTUS_SOURCE_DIR) + "/assets/samples/beat2_scott_excerpt.wav"; }

inline std::shared_ptr<const Model> tiny_model() {
  static std::shared_ptr<const Model> m = load_model_shared(tiny_model_path());
  return m;
}

// The trained shipped model: smoothness checks need real motion, not random-weight noise.
inline std::shared_ptr<const Model> shipped_model() {
  static std::shared_ptr<const Model> m =
      load_model_shared(std::string(MOTUS_SOURCE_DIR) + "/assets/models/default.safetensors");
  return m;
}

// Collects every published pose.
struct Collect : PoseSink {
  std::vector<TimedPose> poses;
  bool ended = false;
  void on_pose(const TimedPose& p) override { poses.push_back(p); }
  void on_end() override { ended = true; }
};

// Largest bone rotation change between two poses, radians.
inline double pose_step(const Pose& a, const Pose& b) {
  double m = 0;
  for (size_t i = 0; i < a.rotations.size(); ++i) {
    const float d = std::min(1.0f, std::abs(glm::dot(a.rotations[i], b.rotations[i])));
    m = std::max(m, 2.0 * std::acos(static_cast<double>(d)));
  }
  return m;
}

// Mean over joints of the per-frame rotation angle: one joint flipping cannot decide it.
inline double pose_step_mean(const Pose& a, const Pose& b) {
  double sum = 0;
  for (size_t i = 0; i < a.rotations.size(); ++i) {
    const float d = std::min(1.0f, std::abs(glm::dot(a.rotations[i], b.rotations[i])));
    sum += 2.0 * std::acos(static_cast<double>(d));
  }
  return a.rotations.empty() ? 0 : sum / static_cast<double>(a.rotations.size());
}

inline double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1)))];
}

// Live mode on the tiny model: hop 8 frames, so a window's first frame waits 12 frames (400 ms)
// for its speech; the fixed 0.6 s playout delay leaves the tiny model ample time.
inline PipelineOptions tiny_live_options() {
  PipelineOptions o;
  o.mode = PipelineMode::kLive;
  o.threads = 1;
  o.sampler.steps = 2;
  o.live = {24, 12, 4, 4, 0.6};
  return o;
}

// Feeds 16 kHz `audio` paced at real time in 20 ms chunks, as a microphone would, then finishes.
inline void feed_realtime(Pipeline& p, const std::vector<float>& audio) {
  const size_t chunk = 320;
  const double t0 = now_seconds();
  for (size_t i = 0; i < audio.size(); i += chunk) {
    const size_t n = std::min(chunk, audio.size() - i);
    const double t = t0 + static_cast<double>(i) / kAudioRate;
    sleep_until_seconds(t + static_cast<double>(n) / kAudioRate);
    p.feed_audio(audio.data() + i, n, kAudioRate, t);
  }
  p.finish();
}

}  // namespace motus::test
