// The output low-pass (runtime/stream/pose_smoother.h): a second-order Butterworth per channel,
// measured against its analytic response, and the Pipeline applying it to every published pose.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include <glm/gtc/quaternion.hpp>

#include "runtime/error.h"
#include "runtime/motion/skeleton.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/pose_smoother.h"
#include "stream_test_util.h"

using namespace motus;
using namespace motus::test;

namespace {
constexpr double kPi = std::numbers::pi;

Pose rest_pose() {
  Pose p;
  p.rotations.assign(static_cast<size_t>(kCanonicalBones), glm::quat(1, 0, 0, 0));
  p.root_position = glm::vec3(0, 1, 0);
  return p;
}

// |H(f)| of the Butterworth low-pass after the bilinear transform with pre-warping.
double analytic_gain(double f, double fc, double fs) {
  const double r = std::tan(kPi * f / fs) / std::tan(kPi * fc / fs);
  return 1.0 / std::sqrt(1.0 + r * r * r * r);
}

// Amplitude of the root x channel's response to a unit sinusoid at f Hz, after it settles.
double measured_gain(double f, double fc) {
  PoseSmoother s(fc, 30.0);
  double peak = 0;
  for (int i = 0; i < 3000; ++i) {
    Pose p = rest_pose();
    p.root_position.x = static_cast<float>(std::sin(2 * kPi * f * i / 30.0));
    s.apply(p);
    if (i >= 2000) peak = std::max(peak, std::abs(static_cast<double>(p.root_position.x)));
  }
  return peak;
}
}  // namespace

TEST(PoseSmoother, GainFollowsTheButterworthResponse) {
  for (double f : {0.5, 2.0, 4.0, 8.0, 12.0}) {
    // The peak of a sampled sinusoid undershoots its amplitude by at most 1 - cos(pi f / fs).
    const double g = analytic_gain(f, 4.0, 30.0);
    EXPECT_NEAR(measured_gain(f, 4.0), g, g * (1 - std::cos(kPi * f / 30.0)) + 1e-4) << f << " Hz";
  }
  EXPECT_GT(measured_gain(1.0, 4.0), 0.99);  // gesture band passes
  EXPECT_LT(measured_gain(12.0, 4.0), 0.1);  // frame-to-frame shake does not
}

TEST(PoseSmoother, OffIsExactPassThroughAndTheFirstPoseSetsTheRestState) {
  PoseSmoother off(0.0);
  EXPECT_FALSE(off.enabled());
  EXPECT_EQ(off.lag_seconds(), 0.0);
  Pose p = rest_pose();
  p.rotations[5] = glm::angleAxis(0.7f, glm::normalize(glm::vec3(1, 2, 3)));
  p.root_position = glm::vec3(0.3f, 0.9f, -0.2f);
  Pose q = p;
  off.apply(q);
  EXPECT_EQ(q.root_position, p.root_position);
  EXPECT_EQ(q.rotations, p.rotations);

  // A held pose stays exactly where it is: no ramp in from zero at the start of a stream.
  PoseSmoother on(4.0);
  for (int i = 0; i < 60; ++i) {
    Pose r = p;
    on.apply(r);
    EXPECT_NEAR(r.root_position.x, p.root_position.x, 1e-6) << i;
    EXPECT_NEAR(glm::dot(r.rotations[5], p.rotations[5]), 1.0f, 1e-6) << i;
  }
}

TEST(PoseSmoother, RampTrailsByTheReportedLag) {
  PoseSmoother s(4.0, 30.0);
  // sqrt(2) / (2 pi fc) for the analogue prototype; the bilinear transform keeps it within a few %.
  EXPECT_NEAR(s.lag_seconds(), std::numbers::sqrt2 / (2 * kPi * 4.0), 0.005);
  const double v = 0.5;  // m/s
  double in = 0, out = 0;
  for (int i = 0; i < 300; ++i) {
    Pose p = rest_pose();
    in = v * i / 30.0;
    p.root_position.z = static_cast<float>(in);
    s.apply(p);
    out = p.root_position.z;
  }
  EXPECT_NEAR((in - out) / v, s.lag_seconds(), 1e-4);
}

TEST(PoseSmoother, QuaternionSignFlipsAreNotMotion) {
  // q and -q are the same rotation: an input that alternates between them holds still, and the
  // output stays a unit quaternion of that rotation.
  PoseSmoother s(4.0);
  const glm::quat q = glm::angleAxis(1.2f, glm::normalize(glm::vec3(0.2f, 1, 0.4f)));
  for (int i = 0; i < 90; ++i) {
    Pose p = rest_pose();
    p.rotations[7] = (i % 2) ? -q : q;
    s.apply(p);
    EXPECT_NEAR(glm::length(p.rotations[7]), 1.0f, 1e-5f) << i;
    EXPECT_NEAR(std::abs(glm::dot(p.rotations[7], q)), 1.0f, 1e-5f) << i;
  }
}

TEST(PoseSmoother, RemovesShakeAndKeepsTheGesture) {
  // A 1 Hz, 40-degree elbow swing with a +-3 degree frame-to-frame alternation on top.
  PoseSmoother s(4.0);
  double err_in = 0, err_out = 0;
  const double lag = s.lag_seconds();
  int n = 0;
  for (int i = 0; i < 300; ++i) {
    const double t = i / 30.0;
    const double clean = 0.35 * std::sin(2 * kPi * t);
    const double shaken = clean + ((i % 2) ? 0.05 : -0.05);
    Pose p = rest_pose();
    p.rotations[9] = glm::angleAxis(static_cast<float>(shaken), glm::vec3(1, 0, 0));
    s.apply(p);
    if (i < 60) continue;
    const double angle = 2.0 * std::atan2(p.rotations[9].x, p.rotations[9].w);
    const double clean_lagged = 0.35 * std::sin(2 * kPi * (t - lag));
    err_in += std::abs(shaken - clean);
    err_out += std::abs(angle - clean_lagged);
    ++n;
  }
  EXPECT_LT(err_out / n, 0.1 * err_in / n);  // the shake is cut by more than 10x
}

TEST(PoseSmoother, ANonFinitePoseDoesNotPoisonTheStream) {
  PoseSmoother s(4.0);
  Pose p = rest_pose();
  s.apply(p);
  Pose bad = rest_pose();
  bad.rotations[3].x = std::numeric_limits<float>::quiet_NaN();
  s.apply(bad);
  EXPECT_TRUE(std::isnan(bad.rotations[3].x));  // passed through, not hidden
  for (int i = 0; i < 10; ++i) {
    Pose q = rest_pose();
    q.root_position.x = 0.5f;
    s.apply(q);
    ASSERT_TRUE(std::isfinite(q.root_position.x) && std::isfinite(q.rotations[3].x)) << i;
    EXPECT_NEAR(q.root_position.x, 0.5f, 1e-6f) << i;  // restarted at rest on the next good pose
  }
}

TEST(PoseSmoother, RefusesCutoffsOutsideTheBand) {
  EXPECT_THROW(PoseSmoother(-1.0), ArgumentError);
  EXPECT_THROW(PoseSmoother(15.0, 30.0), ArgumentError);  // Nyquist
  EXPECT_THROW(PoseSmoother{std::numeric_limits<double>::quiet_NaN()}, ArgumentError);
  EXPECT_THROW(PoseSmoother{std::numeric_limits<double>::infinity()}, ArgumentError);
  EXPECT_NO_THROW(PoseSmoother(14.9, 30.0));
}

TEST(PoseSmoother, AlignedTakesTheLagOutAndHoldsAtTheEnd) {
  // A step at frame 100: the causal filter crosses half way ~2 frames late, the aligned one on time.
  auto step_pose = [](int f) {
    Pose p = rest_pose();
    p.root_position.x = f >= 100 ? 1.0f : 0.0f;
    return p;
  };
  PoseSmoother causal(4.0);
  AlignedPoseSmoother aligned(4.0);
  EXPECT_EQ(aligned.advance_frames(), 2);  // round(1.69 frames)
  EXPECT_NEAR(aligned.residual_lag_seconds(), causal.lag_seconds() - 2 / 30.0, 1e-12);
  std::vector<float> c, a;
  std::vector<int64_t> frames;
  auto emit = [&](TimedPose&& tp) {
    frames.push_back(tp.frame);
    a.push_back(tp.pose.root_position.x);
  };
  for (int f = 0; f < 200; ++f) {
    Pose p = step_pose(f);
    causal.apply(p);
    c.push_back(p.root_position.x);
    TimedPose tp;
    tp.frame = f;
    tp.pose = step_pose(f);
    aligned.push(std::move(tp), emit);
  }
  EXPECT_EQ(a.size(), 198u);  // two frames wait for their look-ahead
  aligned.flush(emit);
  ASSERT_EQ(a.size(), 200u);
  for (int f = 0; f < 200; ++f) ASSERT_EQ(frames[f], f);
  for (int f = 0; f + 2 < 200; ++f) ASSERT_EQ(a[f], c[f + 2]) << f;  // the causal output, advanced
  auto half = [](const std::vector<float>& v) {
    for (size_t i = 1; i < v.size(); ++i)
      if (v[i] >= 0.5f) return static_cast<double>(i - 1) + (0.5 - v[i - 1]) / (v[i] - v[i - 1]);
    return -1.0;
  };
  EXPECT_GT(half(c) - 99.5, 1.3);               // ~1.7 frames late
  EXPECT_LT(std::abs(half(a) - 99.5), 0.5);     // on time
  EXPECT_NEAR(a.back(), 1.0f, 1e-3f);           // the held end settles on the last pose
}

namespace {
std::vector<TimedPose> run_offline(std::shared_ptr<const Model> model, const std::vector<float>& audio, double smooth_hz,
                                   PipelineStats* stats = nullptr) {
  PipelineOptions o;
  o.mode = PipelineMode::kOffline;
  o.threads = 1;
  o.sampler.steps = 2;
  o.seed = 3;
  o.smooth_hz = smooth_hz;
  Pipeline p(std::move(model), o);
  Collect c;
  p.add_sink(&c);
  p.feed_audio(audio.data(), audio.size(), kAudioRate, 0);
  p.finish();
  if (stats) *stats = p.stats();
  EXPECT_TRUE(c.ended);
  return c.poses;
}
}  // namespace

TEST(PoseSmoother, PipelinePublishesTheFilteredMotionToEverySink) {
  std::vector<float> audio = load_audio_16k(sample_speech());
  audio.resize(std::min(audio.size(), static_cast<size_t>(kAudioRate) * 12));
  PipelineStats st;
  const auto raw = run_offline(tiny_model(), audio, 0.0, &st);
  EXPECT_EQ(st.smooth_hz, 0.0);
  EXPECT_EQ(st.smooth_lag, 0.0);
  const auto smooth = run_offline(tiny_model(), audio, 4.0, &st);
  EXPECT_EQ(st.smooth_hz, 4.0);
  EXPECT_LT(std::abs(st.smooth_lag), 0.5 / 30.0);  // offline: the lag is compensated
  ASSERT_EQ(raw.size(), smooth.size());
  ASSERT_GT(raw.size(), 300u);
  // The published motion is exactly the unfiltered stream through one AlignedPoseSmoother, and
  // every frame keeps its own number and time.
  AlignedPoseSmoother ref(4.0);
  std::vector<TimedPose> want;
  auto emit = [&](TimedPose&& tp) { want.push_back(std::move(tp)); };
  for (const TimedPose& tp : raw) ref.push(TimedPose(tp), emit);
  ref.flush(emit);
  ASSERT_EQ(want.size(), smooth.size());
  for (size_t f = 0; f < raw.size(); ++f) {
    ASSERT_EQ(smooth[f].frame, static_cast<int64_t>(f));
    ASSERT_EQ(smooth[f].time, raw[f].time);
    ASSERT_EQ(want[f].pose.root_position, smooth[f].pose.root_position) << f;
    ASSERT_EQ(want[f].pose.rotations, smooth[f].pose.rotations) << f;
  }
  // A model file without smooth_hz (the tiny test model) defaults to no smoothing.
  run_offline(tiny_model(), audio, -1.0, &st);
  EXPECT_EQ(st.smooth_hz, 0.0);
}

TEST(PoseSmoother, ShippedModelCarriesItsDefault) {
  auto model = shipped_model();
  EXPECT_GT(model->config().smooth_hz, 0.0f);
  std::vector<float> audio = load_audio_16k(sample_speech());
  audio.resize(static_cast<size_t>(kAudioRate) * 2);
  PipelineStats st;
  run_offline(model, audio, -1.0, &st);
  EXPECT_EQ(st.smooth_hz, model->config().smooth_hz);
}
