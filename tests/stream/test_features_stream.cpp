// The extractor's contract: chunking never changes a value, frame timing is exact, and each
// feature measures what it claims on signals whose answer is known.
#include "runtime/error.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "test_audio_util.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace motus;
using namespace motus::test;

namespace {

std::vector<float> streamed(const std::vector<float>& x, size_t chunk) {
  return extract_features_chunked(x.data(), x.size(), chunk);
}

float at(const std::vector<float>& f, int64_t frame, int index) { return f[frame * kFeatureDim + index]; }

}  // namespace

TEST(Features, FrameCentresAndCounts) {
  EXPECT_EQ(frame_center(0), 0);
  EXPECT_EQ(frame_center(1), 533);
  EXPECT_EQ(frame_center(2), 1067);
  EXPECT_EQ(frame_center(3), 1600);
  EXPECT_EQ(frame_center(30), 16000);
  EXPECT_EQ(frame_count(0), 0);
  EXPECT_EQ(frame_count(1), 1);
  EXPECT_EQ(frame_count(534), 2);   // frame 1 is at 533.33 samples
  EXPECT_EQ(frame_count(533), 1);
  EXPECT_EQ(frame_count(16000), 30);
  EXPECT_EQ(frame_count(16001), 31);
  for (size_t n : {0, 1, 533, 534, 1600, 16000, 16001}) {
    std::vector<float> x(n, 0.1f);
    EXPECT_EQ(extract_features(x.data(), x.size()).size(), static_cast<size_t>(frame_count(n)) * kFeatureDim) << n;
  }
}

TEST(Features, ChunkingNeverChangesAValue) {
  auto x = load_audio_16k(sample_speech());
  x.resize(6 * 16000);  // 6 s of speech keeps the 1-sample case quick under sanitizers
  const auto whole = extract_features(x.data(), x.size());
  ASSERT_EQ(whole.size(), 180u * kFeatureDim);
  for (size_t chunk : {1, 7, 160, 533, 1601, 16000, 160000}) {
    SCOPED_TRACE(chunk);
    const auto s = streamed(x, chunk);
    ASSERT_EQ(s.size(), whole.size());
    double diff = 0;
    for (size_t i = 0; i < s.size(); ++i) diff = std::max(diff, static_cast<double>(std::fabs(s[i] - whole[i])));
    EXPECT_LE(diff, 1e-5);
  }
}

TEST(Features, LookaheadIsExact) {
  const int la = FeatureExtractor::lookahead_samples();
  EXPECT_EQ(la, 496);
  const auto x = sine(150, 16000, 16000);
  for (int64_t frame : {0, 1, 2, 7}) {
    FeatureExtractor fx;
    std::vector<float> out;
    const size_t need = static_cast<size_t>(frame_center(frame) + la);
    fx.push(x.data(), need - 1);
    EXPECT_EQ(fx.pop(out), static_cast<size_t>(frame)) << "frame " << frame << " emitted early";
    fx.push(x.data() + need - 1, 1);
    EXPECT_EQ(fx.pop(out), 1u) << "frame " << frame << " not emitted when its samples arrived";
    EXPECT_EQ(fx.frames_emitted(), frame + 1);
  }
}

TEST(Features, ToneGivesPitchVoicingEnergyAndMelPeak) {
  const double f0 = 200, amp = 0.5;
  const auto x = sine(f0, 16000, 32000, amp);
  const auto f = extract_features(x.data(), x.size());
  for (int64_t i = 5; i < 55; ++i) {
    EXPECT_NEAR(at(f, i, kPitchIndex), std::log(f0), 0.01) << i;
    EXPECT_GT(at(f, i, kVoicingIndex), 0.9f);
    EXPECT_NEAR(at(f, i, kPitchDeltaIndex), 0.0, 1e-3);
    EXPECT_NEAR(at(f, i, kLogEnergyIndex), std::log(amp * amp / 2), 0.02);
  }
  // The loudest mel band contains 200 Hz: Slaney bands are 46 Hz apart below 1 kHz.
  int peak = 0;
  for (int m = 1; m < kMelBands; ++m)
    if (at(f, 20, kMelOffset + m) > at(f, 20, kMelOffset + peak)) peak = m;
  // Band m is centred at (m + 1) * hz_per_step in the linear part (66 edges over 0..45.25 mel).
  const double top_mel = 15 + std::log(8.0) / (std::log(6.4) / 27);
  const double hz_per_step = top_mel / 65 * 200.0 / 3;
  EXPECT_NEAR((peak + 1) * hz_per_step, f0, hz_per_step / 2 + 1);
}

TEST(Features, SilenceIsUnvoicedAtTheFloor) {
  std::vector<float> x(16000, 0.0f);
  const auto f = extract_features(x.data(), x.size());
  for (int64_t i = 0; i < 30; ++i) {
    EXPECT_FLOAT_EQ(at(f, i, kMelOffset), -100.0f);
    EXPECT_FLOAT_EQ(at(f, i, kPitchIndex), 0.0f);
    EXPECT_FLOAT_EQ(at(f, i, kVoicingIndex), 0.0f);
    EXPECT_FLOAT_EQ(at(f, i, kOnsetIndex), 0.0f);
    EXPECT_NEAR(at(f, i, kLogEnergyIndex), std::log(1e-10), 1e-4);
  }
}

TEST(Features, OnsetFiresWhereSoundStarts) {
  std::vector<float> x(32000, 0.0f);
  uint32_t rng = 1;
  for (size_t i = 16000; i < x.size(); ++i) {
    rng = rng * 1664525u + 1013904223u;
    x[i] = static_cast<float>((rng >> 8) / double(1 << 24) - 0.5);
  }
  const auto f = extract_features(x.data(), x.size());
  int best = 0;
  for (int i = 1; i < 60; ++i)
    if (at(f, i, kOnsetIndex) > at(f, best, kOnsetIndex)) best = i;
  EXPECT_GE(best, 29);  // frames 29/30 straddle sample 16000
  EXPECT_LE(best, 30);
  EXPECT_GT(at(f, best, kOnsetIndex), 10.0f);
  EXPECT_LT(at(f, 45, kOnsetIndex), 3.0f);
}

TEST(Features, PushAfterFinishIsAnError) {
  FeatureExtractor fx;
  const float z = 0;
  fx.push(&z, 1);
  fx.finish();
  EXPECT_THROW(fx.push(&z, 1), RuntimeError);
  fx.reset();
  fx.push(&z, 1);
  fx.finish();
  std::vector<float> out;
  EXPECT_EQ(fx.pop(out), 1u);
}
