// Live scheduling on the real engine (tiny random-weight model), replayed in real time: every
// frame is published in order, misses from an artificially slowed model are counted and ride
// on the hold / blend-back path without jumps. No wall-clock thresholds: the slow model sleeps
// longer than the playout delay, so its windows are late on any machine.
#include <gtest/gtest.h>

#include <time.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <thread>

#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/pose_smoother.h"
#include "runtime/stream/resample.h"
#include "stream_test_util.h"
#include "tests/support/wrapped_model.h"

using namespace motus;
using namespace motus::test;

namespace {
// The real generator, with every `every`-th call after the first `from` (the warm-up's included)
// delayed by `delay_s`: every = 1 is a machine that got busy mid-stream.
class SlowModel : public motus::test::WrappedModel {
 public:
  SlowModel(std::unique_ptr<WindowModel> inner, double delay_s, int every, int from = 0)
      : WrappedModel(std::move(inner)), delay_s_(delay_s), every_(every), from_(from) {}
  std::vector<std::vector<float>> generate(std::span<const WindowRequest> r, const SamplerSettings& s) override {
    auto out = inner_->generate(r, s);
    if (++calls_ > from_ && (calls_ - from_) % every_ == 0) std::this_thread::sleep_for(std::chrono::duration<double>(delay_s_));
    return out;
  }

 private:
  double delay_s_;
  int every_, from_;
  int calls_ = 0;
};

// Records the style of every window it is asked for.
class StyleRecorder : public motus::test::WrappedModel {
 public:
  using WrappedModel::WrappedModel;
  std::vector<std::vector<float>> generate(std::span<const WindowRequest> r, const SamplerSettings& s) override {
    for (const WindowRequest& w : r) styles.emplace_back(w.emotion, w.identity);
    return inner_->generate(r, s);
  }
  std::vector<std::pair<int, int>> styles;  // model thread only; read after finish()
};

// The slow model's 0.6 s sleep cannot fit in tiny_live_options()'s 0.6 s playout delay.
PipelineOptions live_options() { return tiny_live_options(); }

std::vector<float> speech_seconds(double s) {
  std::vector<float> a = load_audio_16k(sample_speech());
  a.resize(static_cast<size_t>(s * kAudioRate));
  return a;
}
}  // namespace

TEST(LiveSched, SlowModelMissesAreHeldWithoutStallsOrJumps) {
  // Jumps are judged against real motion, so this runs the trained shipped model, at its own live
  // steps and guidance: behind the SlowModel wrapper the pipeline sees no file and would fall
  // back to the runtime's ω 3, which on a guidance-distilled model is motion no user gets.
  auto inner = make_generator_model(shipped_model(), 1, 1, 24);
  PipelineOptions o = live_options();
  o.sampler.steps = shipped_model()->config().default_steps(true);
  o.sampler.guidance = shipped_model()->config().default_guidance(true);
  Pipeline p(std::make_unique<SlowModel>(std::move(inner), 0.6, 3), o);
  Collect c;
  p.add_sink(&c);
  const auto audio = speech_seconds(5.0);
  feed_realtime(p, audio);
  ASSERT_TRUE(c.ended);
  // No stall: every frame of the speech, in order, once.
  ASSERT_EQ(static_cast<int64_t>(c.poses.size()), frame_count(audio.size()));
  for (size_t f = 0; f < c.poses.size(); ++f) ASSERT_EQ(c.poses[f].frame, static_cast<int64_t>(f));
  const PipelineStats st = p.stats();
  EXPECT_GE(st.deadline_misses, 1);
  EXPECT_EQ(st.frames, static_cast<int64_t>(c.poses.size()));
  int hold = 0, back = 0;
  // Speeds are means over joints per frame, so one joint flipping cannot decide the comparison.
  double model_max = 0, edge_max = 0, model_sum = 0, edge_sum = 0;
  int model_n = 0, edge_n = 0;
  for (size_t f = 1; f < c.poses.size(); ++f) {
    const auto s0 = c.poses[f - 1].source, s1 = c.poses[f].source;
    hold += s1 == PoseSource::kHold;
    back += s1 == PoseSource::kBlendIn;
    const double step = pose_step_mean(c.poses[f - 1].pose, c.poses[f].pose);
    if (s0 == PoseSource::kModel && s1 == PoseSource::kModel) {
      model_max = std::max(model_max, step);
      model_sum += step;
      ++model_n;
    } else {
      edge_max = std::max(edge_max, step);
      edge_sum += step;
      ++edge_n;
    }
  }
  EXPECT_GT(hold, 0);
  EXPECT_GT(back, 0);
  ASSERT_GT(model_n, 0);
  ASSERT_GT(edge_n, 0);
  ASSERT_GT(model_max, 0.0);
  // Entering, riding and leaving the miss path moves no faster than the model's own motion.
  // The blend back in catches up over `blend_back` (8) frames, so its fastest frame may exceed
  // the model's own fastest (0.64x here with gd3 at its live settings; 1.52x and 2.2x with gd2 and
  // gd3 at 2 steps and ω 3); a jump (the gap closed in one frame) would be about 8 times the catch-up.
  EXPECT_LE(edge_sum / edge_n, model_sum / model_n);
  EXPECT_LE(edge_max, 2.0 * model_max);
  // Latency is measured on every frame and is at least the playout delay.
  EXPECT_EQ(st.latency.samples, st.frames);
  EXPECT_GE(st.latency.p50_ms, 600.0);
}

TEST(LiveSched, AMeasuredDelayGrowsWhenTheModelSlowsSoTheMissesStop) {
  // From its 4th window on, every window takes 0.2 s longer than the warm-up measured (far past
  // the floor's margin, on any machine): the first such windows are late, then the delay grows
  // by what they needed and the rest of the stream plays without a miss, every frame in order.
  PipelineOptions o = live_options();
  o.live.playout_delay = 0;
  Pipeline p(std::make_unique<SlowModel>(make_generator_model(tiny_model(), 1, 1, 24), 0.2, 1, 6 + 3), o);
  Collect c;
  p.add_sink(&c);
  const auto audio = speech_seconds(9.0);
  feed_realtime(p, audio);
  ASSERT_EQ(static_cast<int64_t>(c.poses.size()), frame_count(audio.size()));
  for (size_t f = 0; f < c.poses.size(); ++f) ASSERT_EQ(c.poses[f].frame, static_cast<int64_t>(f));
  const PipelineStats st = p.stats();
  EXPECT_GE(st.deadline_misses, 1);
  EXPECT_LT(st.window_slack_min, 0.0);
  EXPECT_GE(st.window_ms.p50_ms, 200.0);
  // The floor held two ticks of margin past the model, and the grown delay keeps a one-tick
  // guard: it grows by the 0.2 s less about a tick.
  const double grown = st.playout_initial + 0.2 - 2.0 / 30;
  EXPECT_GE(st.playout_max, grown);
  EXPECT_DOUBLE_EQ(st.playout_delay, st.playout_max);  // no quiet stretch to ease back in
  int late_holds = 0, early_holds = 0;
  for (const TimedPose& tp : c.poses) {
    const bool held = tp.source == PoseSource::kHold || tp.source == PoseSource::kBlendIn;
    (tp.frame >= 6 * 30 ? late_holds : early_holds) += held;
  }
  EXPECT_GT(early_holds, 0);
  EXPECT_EQ(late_holds, 0);
  // The delay the last frames were published at is the grown one.
  EXPECT_GE(c.poses.back().publish_time - c.poses.back().capture_time, grown);
}

TEST(LiveSched, AModelSlowerThanTheHopIsToldAtStartWithAHopThatFits) {
  // Every window (the warm-up's too) takes at least 0.3 s, past tiny_live_options()'s budget of
  // one 8-frame hop (267 ms): the stream says so once, at start, with a window that fits, and
  // its stats carry the budget and what the warm-up measured.
  PipelineOptions o = live_options();
  o.live.playout_delay = 0;
  ASSERT_EQ(o.live.hop(), 8);
  auto ring = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(64);
  spdlog::default_logger()->sinks().push_back(ring);
  {
    Pipeline p(std::make_unique<SlowModel>(make_generator_model(tiny_model(), 1, 1, 24), 0.3, 1), o);
    Collect c;
    p.add_sink(&c);
    feed_realtime(p, speech_seconds(1.5));
    const PipelineStats st = p.stats();
    EXPECT_DOUBLE_EQ(st.window_budget, 8.0 / 30.0);
    EXPECT_GE(st.warmup_window, 0.3);
  }
  spdlog::default_logger()->sinks().pop_back();
  int warned = 0;
  for (const std::string& line : ring->last_formatted())
    if (line.find("more than the 267 ms between windows") != std::string::npos) {
      ++warned;
      EXPECT_NE(line.find("a live window of "), std::string::npos) << line;
    }
  EXPECT_EQ(warned, 1);
}

TEST(LiveSched, RealModelStreamsEveryFrameAndTakesStyleChanges) {
  PipelineOptions o = live_options();
  o.live.playout_delay = 0;  // derived from a warm-up window
  o.smooth_hz = 4.0;         // run ahead over the window's lookahead: the lag is taken out
  Pipeline p(tiny_model(), o);
  Collect c;
  p.add_sink(&c);
  const auto audio = speech_seconds(3.0);
  std::thread styler([&] {
    sleep_until_seconds(now_seconds() + 1.5);
    p.set_style(1 % static_cast<int>(p.model()->config().emotions.size()), 0);
  });
  feed_realtime(p, audio);
  styler.join();
  ASSERT_EQ(static_cast<int64_t>(c.poses.size()), frame_count(audio.size()));
  const PipelineStats st = p.stats();
  EXPECT_GT(st.windows, 0);
  EXPECT_GT(st.playout_delay, 0.0);
  EXPECT_EQ(st.smooth_hz, 4.0);
  // The filter runs 2 frames ahead (its 53 ms lag, rounded; the plan's lookahead is 4): a lead of
  // 14 ms is what is left.
  EXPECT_NEAR(st.smooth_lag, PoseSmoother(4.0).lag_seconds() - 2.0 / 30.0, 1e-12);
  EXPECT_LT(std::abs(st.smooth_lag), 0.02);
  int model = 0;
  for (const auto& tp : c.poses) {
    model += tp.source == PoseSource::kModel;
    EXPECT_GE(tp.publish_time, tp.capture_time);
  }
  EXPECT_GT(model, 0);
  TimedPose q;
  EXPECT_TRUE(p.poll_pose(q));  // the poll queue holds the newest poses too
  // The mouth takes its own short path: every pose carries one, the speech opens it, and it is
  // far fresher than the body, which trails by the playout delay (a ratio within one run).
  float most = 0;
  for (const auto& tp : c.poses) {
    EXPECT_TRUE(tp.face.valid);
    most = std::max(most, tp.face.mouth_open());
  }
  EXPECT_GT(most, 0.3f);
  EXPECT_GT(st.mouth_latency.samples, st.latency.samples / 2);
  EXPECT_LT(st.mouth_latency.p95_ms, 0.25 * st.latency.p50_ms)
      << "mouth " << st.mouth_latency.p95_ms << " ms vs body " << st.latency.p50_ms << " ms";
}

TEST(LiveSched, SmoothingRunsAheadSoTheMotionDoesNotTrail) {
  // The same stream with and without the 4 Hz low-pass (a fixed playout delay, so the windows,
  // and the model's motion, are the same; the shipped model, whose motion is slow enough to line
  // up): the smoothed motion lines up with the raw motion (best shift 0 frames), where a causal
  // filter would trail it by its ~1.6-frame lag.
  const auto audio = speech_seconds(3.0);
  std::vector<std::vector<TimedPose>> runs;
  for (double hz : {0.0, 4.0}) {
    PipelineOptions o = live_options();
    o.smooth_hz = hz;
    o.root = RootPolicy::kFree;
    Pipeline p(shipped_model(), o);
    Collect c;
    p.add_sink(&c);
    feed_realtime(p, audio);
    ASSERT_EQ(p.stats().deadline_misses, 0);
    runs.push_back(c.poses);
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  const int n = static_cast<int>(runs[0].size());
  auto channel = [](const Pose& q, int k) { const glm::quat& r = q.rotations[7 + k % 12]; return (k / 12) ? r.x : r.z; };
  double best_err = 1e30;
  int best_shift = 99;
  for (int shift = -4; shift <= 4; ++shift) {
    double err = 0;
    for (int f = 20; f < n - 20; ++f)
      if (runs[1][f].source == PoseSource::kModel && runs[0][f + shift].source == PoseSource::kModel)
        for (int k = 0; k < 24; ++k) {
          const double d = channel(runs[1][f].pose, k) - channel(runs[0][f + shift].pose, k);
          err += d * d;
        }
    if (err < best_err) {
      best_err = err;
      best_shift = shift;
    }
  }
  EXPECT_EQ(best_shift, 0);
}

TEST(LiveSched, StyleChangesLandAsAPair) {
  // A host flips between two styles as fast as it can while windows launch: every window gets one
  // of the two pairs, never the new emotion with the old identity.
  auto rec = std::make_unique<StyleRecorder>(make_generator_model(tiny_model(), 1, 1, 24));
  StyleRecorder* r = rec.get();
  ASSERT_GE(r->emotions().size(), 2u);
  ASSERT_GE(r->identities().size(), 2u);
  Pipeline p(std::move(rec), live_options());
  std::atomic<bool> done{false};
  std::thread flipper([&] {
    for (int i = 0; !done.load(); ++i) p.set_style(i % 2, i % 2);
  });
  feed_realtime(p, speech_seconds(2.0));
  done = true;
  flipper.join();
  ASSERT_GT(r->styles.size(), 3u);
  for (const auto& [e, i] : r->styles) EXPECT_EQ(e, i) << "torn style: emotion " << e << ", identity " << i;
}

TEST(LiveSched, SilenceIdlesInsteadOfFreezing) {
  PipelineOptions o = live_options();
  o.live.playout_delay = 0;
  Pipeline p(tiny_model(), o);
  Collect c;
  p.add_sink(&c);
  feed_realtime(p, std::vector<float>(kAudioRate * 3, 0.0f));
  ASSERT_EQ(c.poses.size(), 90u);

  int idle = 0;
  double moved = 0;
  for (size_t f = 60; f < c.poses.size(); ++f) {
    idle += c.poses[f].source == PoseSource::kIdle || c.poses[f].source == PoseSource::kHold;
    moved += pose_step(c.poses[f - 1].pose, c.poses[f].pose);
  }
  EXPECT_EQ(idle, 30);
  EXPECT_GT(moved, 0.0);
}

// A host at 48 kHz: its thread only copies into the ring, the tick thread resamples. Measured as
// the feeding thread's CPU time per push against resampling the same push on that thread (a
// ratio, no wall-clock threshold); the stream still gets every frame and a moving mouth.
TEST(LiveSched, HostRateAudioIsResampledOnTheTickThread) {
  const auto audio16 = speech_seconds(3.0);
  std::vector<float> audio48;
  {
    Resampler up(kAudioRate, 48000);
    up.process(audio16.data(), audio16.size(), audio48, true);
  }
  Pipeline p(tiny_model(), live_options());
  Collect c;
  p.add_sink(&c);
  auto thread_cpu = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
  };
  Resampler here(48000, kAudioRate);
  std::vector<float> sink_out;
  sink_out.reserve(4096);
  std::vector<double> feed_s, resample_s;
  const size_t chunk = 960;  // 20 ms
  const double t0 = now_seconds();
  for (size_t i = 0; i < audio48.size(); i += chunk) {
    const size_t n = std::min(chunk, audio48.size() - i);
    const double t = t0 + static_cast<double>(i) / 48000;
    sleep_until_seconds(t + static_cast<double>(n) / 48000);
    double a = thread_cpu();
    EXPECT_TRUE(p.feed_audio(audio48.data() + i, n, 48000, t));
    feed_s.push_back(thread_cpu() - a);
    sink_out.clear();
    a = thread_cpu();
    here.process(audio48.data() + i, n, sink_out, false);
    resample_s.push_back(thread_cpu() - a);
  }
  p.finish();
  EXPECT_NEAR(static_cast<double>(c.poses.size()), static_cast<double>(frame_count(audio16.size())), 1.0);
  EXPECT_EQ(p.stats().audio_dropped, 0);
  float most = 0;
  for (const auto& tp : c.poses) most = std::max(most, tp.face.mouth_open());
  EXPECT_GT(most, 0.3f) << "the lip sync hears the resampled speech";
  std::sort(feed_s.begin(), feed_s.end());
  std::sort(resample_s.begin(), resample_s.end());
  const double feed = feed_s[feed_s.size() / 2], resample = resample_s[resample_s.size() / 2];
  EXPECT_LT(feed, 0.3 * resample) << "feed " << feed * 1e6 << " us vs resampling " << resample * 1e6 << " us";
  std::printf("48 kHz push: %.1f us on the host's thread, resampling it there would be %.1f us\n", feed * 1e6,
              resample * 1e6);
}

TEST(LiveSched, ARateTheResamplerCannotTakeIsRefused) {
  Pipeline p(tiny_model(), live_options());
  const std::vector<float> x(100, 0.0f);
  EXPECT_THROW(p.feed_audio(x.data(), x.size(), 500, -1.0), InputError);
  p.finish();
}
