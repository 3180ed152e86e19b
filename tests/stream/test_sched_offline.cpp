// Offline scheduling on the real engine (tiny random-weight model): chunking invariance,
// smooth seams, any length, silence.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <span>

#include "runtime/motion/representation.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/scheduler_model.h"
#include "runtime/stream/window_plan.h"
#include "stream_test_util.h"
#include "tests/support/wrapped_model.h"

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

namespace {
// Every other window turned by a fixed rotation on every non-root bone, so consecutive windows
// really disagree in their overlap and the cross-fade has work to do. (The shipped model's
// windows agree closely where they overlap: on its own output even a hard cut leaves no mark
// above its frame-to-frame motion, so it could not show that the blend matters.)
class DisagreeingWindows : public WrappedModel {
 public:
  DisagreeingWindows(std::unique_ptr<WindowModel> inner, float angle) : WrappedModel(std::move(inner)), c_(std::cos(angle)), s_(std::sin(angle)) {}
  std::vector<std::vector<float>> generate(std::span<const WindowRequest> r, const SamplerSettings& st) override {
    auto out = inner_->generate(r, st);
    for (auto& rep : out) {
      if (count_++ % 2 == 0) continue;
      const RepLayout& L = rep_layout();
      for (size_t f = 0; f * kRepDim < rep.size(); ++f)
        for (int b = 1; b < kCanonicalBones; ++b)
          for (int c = 0; c < 2; ++c) {  // both 6D columns, rotated about X
            float* v = &rep[f * kRepDim + static_cast<size_t>(L.rot6d[b]) + 3 * c];
            const float y = v[1], z = v[2];
            v[1] = c_ * y - s_ * z;
            v[2] = s_ * y + c_ * z;
          }
    }
    return out;
  }

 private:
  float c_, s_;
  int count_ = 0;
};

// Per-frame joint speed, rad/frame, averaged over the joints: the mean, not the max, so that one
// joint flipping near 180 degrees (as the shipped model's forearms do on some frames) cannot
// decide the figure for the whole body.
std::vector<double> mean_joint_speed(const std::vector<TimedPose>& poses) {
  std::vector<double> v;
  for (size_t f = 1; f < poses.size(); ++f) {
    double sum = 0;
    const auto& a = poses[f - 1].pose.rotations;
    const auto& b = poses[f].pose.rotations;
    for (size_t j = 0; j < a.size(); ++j)
      sum += 2.0 * std::acos(static_cast<double>(std::min(1.0f, std::abs(glm::dot(a[j], b[j])))));
    v.push_back(sum / static_cast<double>(a.size()));
  }
  return v;
}

struct SeamCheck {
  int seams = 0, bad = 0;
  std::string report;
};

// Joint speed at the blend seams against the clip's own 99th percentile: per seam, the mean over
// the frames entering, inside and leaving the cross-fade must be within it (a seam that moves
// faster throughout), and its fastest frame within 1.5x it (a jump). One seam frame above the
// p99 by itself is not a finding: about 1% of all frames are, seams or not.
SeamCheck check_seams(const std::vector<TimedPose>& poses, int blend) {
  const std::vector<double> speed = mean_joint_speed(poses);
  const double p99 = percentile(speed, 0.99);
  OfflinePlan plan;
  SeamCheck c;
  for (int64_t k = 1; plan.start(k) + plan.blend < static_cast<int64_t>(poses.size()); ++k, ++c.seams) {
    double sum = 0, peak = 0;
    int n = 0;
    for (int64_t f = plan.start(k); f <= plan.start(k) + blend; ++f, ++n) {
      sum += speed[static_cast<size_t>(f - 1)];
      peak = std::max(peak, speed[static_cast<size_t>(f - 1)]);
    }
    const bool bad = sum / n > p99 || peak > 1.5 * p99;
    c.bad += bad;
    c.report += "seam " + std::to_string(k) + ": mean " + std::to_string(sum / n) + " peak " + std::to_string(peak) +
                " p99 " + std::to_string(p99) + (bad ? " BAD\n" : "\n");
  }
  return c;
}

// angle 0 = the model's own windows.
std::vector<TimedPose> shipped_with_disagreeing_windows(const std::string& shipped, int blend, float angle) {
  PipelineOptions o = offline_options();
  o.offline.blend = blend;
  o.root = RootPolicy::kFree;
  auto inner = make_generator_model(load_model_shared(shipped), o.threads, o.offline_batch, o.offline.window);
  Pipeline pipe(std::make_unique<DisagreeingWindows>(std::move(inner), angle), o);
  Collect col;
  pipe.add_sink(&col);
  const auto speech = long_speech();
  for (size_t i = 0; i < speech.size(); i += 1600)
    pipe.feed_audio(speech.data() + i, std::min<size_t>(1600, speech.size() - i), kAudioRate, 0);
  pipe.finish();
  return col.poses;
}
}  // namespace

TEST(SchedOffline, SeamSpeedWithinTheClipsOwn99thPercentile) {
  // Random weights give per-frame noise (every frame is as fast as a seam can be), so smoothness
  // is only meaningful on the trained shipped model.
  const std::string shipped = std::string(MOTUS_SOURCE_DIR) + "/assets/models/default.safetensors";
  if (!std::filesystem::exists(shipped)) GTEST_SKIP() << "needs the trained model " << shipped;
  const OfflinePlan plan;
  // The disagreement scales with the model's own motion (3x its p99 joint speed per frame), so
  // the test means the same for a jittery model and a smooth one: a hard cut then jumps by 3x
  // the p99 at every seam, a 30-frame cross-fade spreads that over 31 frames (+0.1x the p99).
  const auto own_poses = shipped_with_disagreeing_windows(shipped, plan.blend, 0);
  const double own_p99 = percentile(mean_joint_speed(own_poses), 0.99);
  const float angle = static_cast<float>(std::min(1.5, 3.0 * own_p99));
  const auto blended = shipped_with_disagreeing_windows(shipped, plan.blend, angle);
  ASSERT_GT(blended.size(), 1500u);
  const SeamCheck ok = check_seams(blended, plan.blend);
  EXPECT_GE(ok.seams, 5);
  EXPECT_EQ(ok.bad, 0) << ok.report;
  // The model's own seams pass too.
  const SeamCheck own = check_seams(own_poses, plan.blend);
  EXPECT_EQ(own.bad, 0) << own.report;
  // The same check on a hard cut (no cross-fade) between the same windows must find the jumps:
  // otherwise it would pass whatever the blend did.
  const SeamCheck cut = check_seams(shipped_with_disagreeing_windows(shipped, 0, angle), plan.blend);
  EXPECT_EQ(cut.bad, cut.seams) << cut.report;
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
