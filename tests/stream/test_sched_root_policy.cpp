// Root policy (runtime/stream/root_policy.h): pinned keeps the avatar in place facing the
// camera over a long stream while keeping its sway; free is the model's own trajectory.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include <glm/gtc/quaternion.hpp>

#include "runtime/error.h"
#include "runtime/motion/representation.h"
#include "runtime/motion/skeleton.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/root_policy.h"
#include "runtime/stream/scheduler_offline.h"
#include "stream_test_util.h"

using namespace motus;
using namespace motus::test;

namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

// A stream that drifts like an integrating model: the heading turns 3 deg/s steadily (180 deg
// in 60 s) and the hips walk 2 cm/s, on top of a 10 deg / 3 cm sway at 0.5 Hz and a forward
// lean, with the spine moving.
Pose drifting_pose(int f) {
  const double t = f / 30.0;
  const double sway = 10 * kDeg * std::sin(2 * kPi * 0.5 * t);
  const double yaw = 3 * kDeg * t + sway;
  Pose p;
  p.rotations.assign(static_cast<size_t>(kCanonicalBones), glm::quat(1, 0, 0, 0));
  const glm::quat lean = glm::angleAxis(0.2f, glm::vec3(1, 0, 0));
  p.rotations[0] = glm::angleAxis(static_cast<float>(yaw), glm::vec3(0, 1, 0)) * lean;
  p.rotations[1] = glm::angleAxis(static_cast<float>(0.3 * std::sin(t)), glm::vec3(0, 0, 1));
  p.root_position = glm::vec3(static_cast<float>(0.02 * t + 0.03 * std::sin(2 * kPi * 0.5 * t)),
                              static_cast<float>(0.98 + 0.01 * std::sin(3 * t)), static_cast<float>(0.01 * t));
  return p;
}

double wrapped(double a) { return std::remainder(a, 2 * kPi); }
}  // namespace

TEST(SchedRootPolicy, PinnedHoldsHeadingAndPlaceButKeepsSway) {
  RootFilter pinned(RootPolicy::kPinned, 30.0, 3.0);
  double max_late_yaw = 0, max_late_xz = 0, yaw_lo = 1e9, yaw_hi = -1e9;
  for (int f = 0; f < 60 * 30; ++f) {
    const Pose in = drifting_pose(f);
    Pose out = in;
    pinned.apply(out);
    // Height, the lean and every other bone are the model's.
    EXPECT_FLOAT_EQ(out.root_position.y, in.root_position.y);
    for (size_t b = 1; b < in.rotations.size(); ++b) ASSERT_EQ(out.rotations[b], in.rotations[b]);
    const glm::vec3 up_in = in.rotations[0] * glm::vec3(0, 1, 0), up_out = out.rotations[0] * glm::vec3(0, 1, 0);
    EXPECT_NEAR(up_in.y, up_out.y, 1e-5f) << "the tilt away from vertical is kept";
    const double yaw = heading_yaw(out.rotations[0]);
    if (f >= 30 * 30) {  // after the low-pass has settled
      max_late_yaw = std::max(max_late_yaw, std::abs(yaw));
      max_late_xz = std::max(max_late_xz, static_cast<double>(std::hypot(out.root_position.x, out.root_position.z)));
    }
    if (f >= 50 * 30) yaw_lo = std::min(yaw_lo, yaw), yaw_hi = std::max(yaw_hi, yaw);
  }
  // Unfiltered, the heading is 180 deg away after 60 s and the hips 1.3 m from the start.
  EXPECT_GT(std::abs(wrapped(heading_yaw(drifting_pose(60 * 30 - 1).rotations[0]))), 170 * kDeg);
  // Pinned: the sway (10 deg, 3 cm) and no residue of the steady drift.
  EXPECT_LT(max_late_yaw, 13 * kDeg);
  EXPECT_LT(max_late_xz, 0.05);
  // The 0.5 Hz sway (20 deg peak to peak) passes.
  EXPECT_GT(yaw_hi - yaw_lo, 17 * kDeg);
}

TEST(SchedRootPolicy, FreeIsTheModelsTrajectory) {
  RootFilter free(RootPolicy::kFree);
  for (int f = 0; f < 300; ++f) {
    const Pose in = drifting_pose(f);
    Pose out = in;
    free.apply(out);
    ASSERT_EQ(out.root_position, in.root_position);
    ASSERT_EQ(out.rotations, in.rotations);
  }
}

TEST(SchedRootPolicy, HeadingUnwrapsAcrossPlusMinusPi) {
  // A heading that keeps turning through +-180 deg must not make the pinned output jump.
  RootFilter pinned(RootPolicy::kPinned, 30.0, 3.0);
  double prev = 0, max_step = 0;
  for (int f = 0; f < 30 * 40; ++f) {
    Pose p = drifting_pose(0);
    p.rotations[0] = glm::angleAxis(static_cast<float>(20 * kDeg * f / 30.0), glm::vec3(0, 1, 0));
    pinned.apply(p);
    const double yaw = heading_yaw(p.rotations[0]);
    if (f > 0) max_step = std::max(max_step, std::abs(wrapped(yaw - prev)));
    prev = yaw;
  }
  EXPECT_LT(max_step, 1.0 * kDeg);  // 20 deg/s is 0.67 deg a frame before filtering
  EXPECT_LT(std::abs(prev), 5 * kDeg);  // a steady turn is drift: gone, not 800 deg
}

TEST(SchedRootPolicy, ParsesNames) {
  EXPECT_EQ(parse_root_policy("pinned"), RootPolicy::kPinned);
  EXPECT_EQ(parse_root_policy("free"), RootPolicy::kFree);
  EXPECT_THROW(parse_root_policy("locked"), ArgumentError);
  EXPECT_THROW(RootFilter(RootPolicy::kPinned, 30.0, 0.0), ArgumentError);
}

namespace {
std::vector<float> sixty_seconds_of_speech() {
  std::vector<float> a = load_audio_16k(sample_speech()), audio;
  while (audio.size() < static_cast<size_t>(kAudioRate) * 60) audio.insert(audio.end(), a.begin(), a.end());
  audio.resize(static_cast<size_t>(kAudioRate) * 60);
  return audio;
}

PipelineOptions root_options(RootPolicy policy) {
  PipelineOptions o;
  o.mode = PipelineMode::kOffline;
  o.threads = 1;
  o.sampler.steps = 2;
  o.sampler.guidance = 2.0f;
  o.seed = 5;
  o.offline_batch = 2;
  o.root = policy;
  return o;
}

std::vector<TimedPose> run_pipeline(std::shared_ptr<const Model> model, const std::vector<float>& audio,
                                    const PipelineOptions& o) {
  Pipeline p(std::move(model), o);
  Collect c;
  p.add_sink(&c);
  p.feed_audio(audio.data(), audio.size(), kAudioRate, 0);
  p.finish();
  return c.poses;
}
}  // namespace

TEST(SchedRootPolicy, PipelineAppliesItToEveryPoseAndFreeMatchesTheScheduler) {
  // Free reproduces what the scheduler generates (run here directly, without the pipeline);
  // pinned differs from it only in the root.
  const auto audio = sixty_seconds_of_speech();
  const auto pinned = run_pipeline(tiny_model(), audio, root_options(RootPolicy::kPinned));
  const auto free = run_pipeline(tiny_model(), audio, root_options(RootPolicy::kFree));

  const PipelineOptions o = root_options(RootPolicy::kFree);
  auto wm = make_generator_model(tiny_model(), 1, o.offline_batch, o.offline.window);
  OfflineSettings s;
  s.plan = o.offline;
  s.batch = o.offline_batch;
  s.sampler = resolve_sampler(&tiny_model()->config(), false, o.sampler);
  s.seed = o.seed;
  std::vector<TimedPose> direct;
  OfflineScheduler sched(*wm, s, [&](TimedPose&& tp) { direct.push_back(std::move(tp)); });
  sched.add_features(extract_features(audio.data(), audio.size()));
  sched.finish(frame_count(static_cast<int64_t>(audio.size())));

  ASSERT_EQ(free.size(), 1800u);
  ASSERT_EQ(direct.size(), free.size());
  ASSERT_EQ(pinned.size(), free.size());
  int root_differs = 0;
  for (size_t f = 0; f < free.size(); ++f) {
    ASSERT_EQ(free[f].pose.root_position, direct[f].pose.root_position) << f;
    ASSERT_EQ(free[f].pose.rotations, direct[f].pose.rotations) << f;
    ASSERT_EQ(pinned[f].pose.root_position.y, free[f].pose.root_position.y) << f;
    for (size_t b = 1; b < free[f].pose.rotations.size(); ++b)
      ASSERT_EQ(pinned[f].pose.rotations[b], free[f].pose.rotations[b]) << f;
    root_differs += pinned[f].pose.rotations[0] != free[f].pose.rotations[0];
  }
  EXPECT_GT(root_differs, 1000);
}

TEST(SchedRootPolicy, ShippedModelFacesTheCameraAfterAMinuteOfSpeech) {
  // Random weights turn the heading by noise every frame, so the bound is only meaningful on
  // the trained model (which integrates a small yaw-rate bias into a slow turn when free). It
  // runs at the file's own sampler defaults, as `motus render` does: 2 steps at ω 2 on top of a
  // guidance-distilled model is a setting no user gets, and it sways the hips further (gd3: 0.49 m
  // there, 0.19 m at its defaults).
  const std::string shipped = std::string(MOTUS_SOURCE_DIR) + "/assets/models/default.safetensors";
  if (!std::filesystem::exists(shipped)) GTEST_SKIP() << "needs the trained model " << shipped;
  PipelineOptions o = root_options(RootPolicy::kPinned);
  o.sampler.steps.reset();     // the model's offline steps
  o.sampler.guidance.reset();  // and its guidance
  const auto pinned = run_pipeline(load_model_shared(shipped), sixty_seconds_of_speech(), o);
  ASSERT_EQ(pinned.size(), 1800u);
  double max_yaw = 0, max_xz = 0;
  for (const auto& tp : pinned) {
    max_yaw = std::max(max_yaw, static_cast<double>(std::abs(heading_yaw(tp.pose.rotations[0]))));
    max_xz = std::max(max_xz, static_cast<double>(std::hypot(tp.pose.root_position.x, tp.pose.root_position.z)));
  }
  EXPECT_LT(max_yaw, 45 * kDeg) << "turned away from the camera";
  EXPECT_LT(max_xz, 0.3) << "wandered from its place (m)";
}
