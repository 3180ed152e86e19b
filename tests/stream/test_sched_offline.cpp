// Offline scheduling on the real engine (tiny random-weight model): chunking invariance,
// smooth seams, any length, silence.
#include <gtest/gtest.h>

#include <filesystem>

#include "runtime/stream/audio_source.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/window_plan.h"
#include "stream_test_util.h"

using namespace motus;
using namespace motus::test;

namespace {
PipelineOptions offline_options() {
  PipelineOptions o;
  o.mode = PipelineMode::kOffline;
  o.threads = 1;
  o.sampler.steps = 3;
  o.sampler.guidance = 2.0f;
  o.seed = 11;
  o.offline_batch = 2;
  return o;
}

std::vector<TimedPose> render(const std::vector<float>& audio, size_t chunk, PipelineOptions o = offline_options()) {
  Pipeline p(tiny_model(), o);
  Collect c;
  p.add_sink(&c);
  for (size_t i = 0; i < audio.size(); i += chunk)
    p.feed_audio(audio.data() + i, std::min(chunk, audio.size() - i), kAudioRate, static_cast<double>(i) / kAudioRate);
  p.finish();
  EXPECT_TRUE(c.ended);
  return c.poses;
}

std::vector<float> long_speech() {
  // The bundled excerpt three times over (54 s: 6 windows, 5 seams).
  std::vector<float> a = load_audio_16k(sample_speech()), out;
  for (int i = 0; i < 3; ++i) out.insert(out.end(), a.begin(), a.end());
  return out;
}
}  // namespace

TEST(SchedOffline, OutputDoesNotDependOnChunking) {
  std::vector<float> audio = load_audio_16k(sample_speech());
  audio.resize(kAudioRate * 12);  // 360 frames: two windows, one seam
  const auto whole = render(audio, audio.size());
  ASSERT_EQ(static_cast<int64_t>(whole.size()), frame_count(audio.size()));
  for (size_t chunk : {size_t(160), size_t(4999)}) {
    const auto parts = render(audio, chunk);
    ASSERT_EQ(parts.size(), whole.size()) << chunk;
    for (size_t f = 0; f < whole.size(); ++f) {
      ASSERT_EQ(parts[f].frame, static_cast<int64_t>(f));
      ASSERT_EQ(parts[f].pose.root_position, whole[f].pose.root_position) << "chunk " << chunk << " frame " << f;
      for (size_t b = 0; b < whole[f].pose.rotations.size(); ++b)
        ASSERT_EQ(parts[f].pose.rotations[b], whole[f].pose.rotations[b]) << "chunk " << chunk << " frame " << f;
    }
  }
}

TEST(SchedOffline, SeamSpeedWithinTheClipsOwn99thPercentile) {
  // Random weights give per-frame noise (every frame is as fast as a seam can be), so smoothness
  // is only meaningful on the trained shipped model.
  const std::string shipped = std::string(MOTUS_SOURCE_DIR) + "/assets/models/default.safetensors";
  if (!std::filesystem::exists(shipped)) GTEST_SKIP() << "needs the trained model " << shipped;
  PipelineOptions o = offline_options();
  Pipeline pipe(std::shared_ptr<const Model>(Model::load(shipped)), o);
  Collect col;
  pipe.add_sink(&col);
  const auto speech = long_speech();
  for (size_t i = 0; i < speech.size(); i += 1600)
    pipe.feed_audio(speech.data() + i, std::min<size_t>(1600, speech.size() - i), kAudioRate, 0);
  pipe.finish();
  const auto& poses = col.poses;
  ASSERT_GT(poses.size(), 1500u);
  std::vector<double> speed;
  for (size_t f = 1; f < poses.size(); ++f) speed.push_back(pose_step(poses[f - 1].pose, poses[f].pose));
  const double p99 = percentile(speed, 0.99);
  OfflinePlan plan;
  int seams = 0;
  for (int64_t k = 1; plan.start(k) + plan.blend < static_cast<int64_t>(poses.size()); ++k, ++seams) {
    // Speed on entering, inside and leaving the cross-fade.
    for (int64_t f = plan.start(k); f <= plan.start(k) + plan.blend; ++f)
      EXPECT_LE(speed[static_cast<size_t>(f - 1)], p99) << "seam " << k << " frame " << f;
  }
  EXPECT_GE(seams, 5);
}

TEST(SchedOffline, AnyLengthFromOneSecond) {
  std::vector<float> audio = load_audio_16k(sample_speech());
  audio.resize(kAudioRate);
  const auto poses = render(audio, 333);
  EXPECT_EQ(poses.size(), 30u);
  for (const auto& p : poses)
    for (const auto& q : p.pose.rotations) ASSERT_NEAR(glm::length(q), 1.0f, 1e-4f);
}

TEST(SchedOffline, SilenceGivesABreathingIdle) {
  std::vector<float> audio(kAudioRate * 5, 0.0f);
  const auto poses = render(audio, 800);
  ASSERT_EQ(poses.size(), 150u);
  // After the gate's hold (1 s) and fade (0.5 s) the motion is the idle: still moving, gently.
  int idle = 0;
  double moved = 0, max_step = 0;
  for (size_t f = 60; f < poses.size(); ++f) {
    idle += poses[f].source == PoseSource::kIdle;
    moved += pose_step(poses[f - 1].pose, poses[f].pose);
    max_step = std::max(max_step, pose_step(poses[f - 1].pose, poses[f].pose));
  }
  EXPECT_EQ(idle, 90);
  EXPECT_GT(moved, 0.0);       // not a freeze
  EXPECT_LT(max_step, 0.02);   // below 0.6 rad/s on every bone: an idle, not gestures
}
