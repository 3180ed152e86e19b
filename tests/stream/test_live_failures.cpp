// What live mode does with what should never happen: a sink that throws on the tick thread ends
// the stream with its reason instead of terminating the process, and every waiting call returns;
// non-finite and out-of-range samples are made harmless and counted (sample_guard.h).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/sample_guard.h"
#include "stream_test_util.h"

using namespace motus;
using namespace motus::test;

namespace {
struct ThrowingSink : PoseSink {
  int seen = 0;
  void on_pose(const TimedPose&) override {
    if (++seen == 10) throw std::runtime_error("sink exploded at its 10th pose");
  }
};

PipelineOptions live_options() { return tiny_live_options(); }
}  // namespace

TEST(LiveFailures, ThrowingSinkEndsTheStreamWithItsReason) {
  Pipeline p(tiny_model(), live_options());
  ThrowingSink sink;
  p.add_sink(&sink);
  p.start();
  std::vector<float> audio(kAudioRate / 10, 0.01f);
  const double t_end = now_seconds() + 5.0;
  // Feeds in real time until the stream has failed (the 10th pose is due ~0.9 s in).
  while (p.error().empty() && now_seconds() < t_end) {
    p.feed_audio(audio.data(), audio.size());
    sleep_until_seconds(now_seconds() + 0.1);
  }
  EXPECT_NE(p.error().find("sink exploded"), std::string::npos) << p.error();
  EXPECT_EQ(sink.seen, 10);
  TimedPose tp;
  while (p.poll_pose(tp)) {
  }
  EXPECT_FALSE(p.wait_pose(tp, 2.0));  // the queue is closed: no wait until the timeout
  p.finish();                          // returns at once: the stream has ended
}

TEST(LiveFailures, NonFiniteSamplesAreSilenceAndCounted) {
  Pipeline p(tiny_model(), live_options());
  Collect c;
  p.add_sink(&c);
  std::vector<float> audio(kAudioRate, 0.0f);
  for (size_t i = 0; i < audio.size(); ++i) audio[i] = 0.1f * std::sin(0.05f * static_cast<float>(i));
  audio[100] = std::numeric_limits<float>::quiet_NaN();
  audio[200] = -std::numeric_limits<float>::infinity();
  audio[300] = 3e9f;
  const double t0 = now_seconds();
  for (size_t i = 0; i < audio.size(); i += 320) {
    sleep_until_seconds(t0 + static_cast<double>(i + 320) / kAudioRate);
    ASSERT_TRUE(p.feed_audio(audio.data() + i, 320, kAudioRate, t0 + static_cast<double>(i) / kAudioRate));
  }
  p.finish();
  EXPECT_TRUE(p.error().empty());
  ASSERT_EQ(static_cast<int64_t>(c.poses.size()), frame_count(audio.size()));
  for (const auto& tp : c.poses) {
    ASSERT_TRUE(std::isfinite(tp.pose.root_position.x));
    for (const auto& q : tp.pose.rotations) ASSERT_TRUE(std::isfinite(q.w) && std::isfinite(q.x));
  }
  const PipelineStats st = p.stats();
  EXPECT_EQ(st.audio_nonfinite, 2);
  EXPECT_EQ(st.audio_clipped, 1);
  EXPECT_EQ(st.audio_dropped, 0);
}

TEST(SampleGuard, CleansAndCountsOnlyWhatIsBad) {
  std::vector<float> x = {0.5f, -1.0f, std::numeric_limits<float>::quiet_NaN(), 2e4f, -3e38f,
                          std::numeric_limits<float>::infinity(), kMaxSampleMagnitude};
  EXPECT_FALSE(samples_clean(x.data(), x.size()));
  EXPECT_TRUE(samples_clean(x.data(), 2));
  SampleGuardCounts c;
  EXPECT_TRUE(guard_samples(x.data(), x.size(), c));
  EXPECT_EQ(c.nonfinite, 2u);
  EXPECT_EQ(c.clipped, 2u);
  const std::vector<float> want = {0.5f, -1.0f, 0.0f, kMaxSampleMagnitude, -kMaxSampleMagnitude, 0.0f,
                                   kMaxSampleMagnitude};
  EXPECT_EQ(x, want);
  EXPECT_TRUE(samples_clean(x.data(), x.size()));
  EXPECT_FALSE(guard_samples(x.data(), x.size(), c));
}

TEST(OfflineInput, NonFiniteIsAnErrorUnlessGuarded) {
  // The CLI treats a NaN in a file as a bad file; the C library (guard_audio) as silence.
  std::vector<float> audio(kAudioRate, 0.01f);
  audio[500] = std::numeric_limits<float>::quiet_NaN();
  PipelineOptions o;
  o.sampler.steps = 2;
  o.threads = 1;
  {
    Pipeline p(tiny_model(), o);
    EXPECT_THROW(p.feed_audio(audio.data(), audio.size()), InputError);
  }
  o.guard_audio = true;
  Pipeline p(tiny_model(), o);
  Collect c;
  p.add_sink(&c);
  EXPECT_TRUE(p.feed_audio(audio.data(), audio.size()));
  p.finish();
  EXPECT_EQ(static_cast<int64_t>(c.poses.size()), frame_count(audio.size()));
  EXPECT_EQ(p.stats().audio_nonfinite, 1);
}
