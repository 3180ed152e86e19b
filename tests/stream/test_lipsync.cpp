// Lip sync and the face: the vowels of speech whose vowels are known (espeak-ng speaks them to a
// file: installed by `make test`), silence, a quiet microphone, how soon the live mouth opens
// after the voice starts (counted in samples, not wall time), blinking and the emotion preset,
// and the faces the Pipeline publishes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include "runtime/io/audio_io.h"
#include "runtime/stream/face_animator.h"
#include "runtime/stream/features.h"
#include "runtime/stream/lipsync.h"
#include "runtime/stream/pipeline.h"
#include "tests/stream/stream_test_util.h"

using namespace motus;

namespace {

bool have_espeak() { return std::system("espeak-ng --version >/dev/null 2>&1") == 0; }

// `text` spoken by espeak-ng's Japanese voice, slowly, as 16 kHz samples.
std::vector<float> speak(const std::string& text) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("motus_lipsync_" + std::to_string(::getpid()) + ".wav")).string();
  const std::string cmd = "espeak-ng -v ja -s 90 -w '" + path + "' '" + text + "' 2>/dev/null";
  if (std::system(cmd.c_str()) != 0) return {};
  std::vector<float> pcm = load_audio_16k(path);
  std::filesystem::remove(path);
  return pcm;
}

int argmax(const Vowels& v) { return static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin()); }
float open(const Vowels& v) { return v[0] + v[1] + v[2] + v[3] + v[4]; }

}  // namespace

TEST(LipSync, EachSpokenVowelIsTheOneTheMouthShows) {
  if (!have_espeak()) GTEST_SKIP() << "espeak-ng not installed (make test installs it)";
  const char* names = "AIUEO";
  const std::string vowels[5] = {"あああああ", "いいいいい", "ううううう", "えええええ", "おおおおお"};
  for (int v = 0; v < 5; ++v) {
    const std::vector<float> pcm = speak(vowels[v]);
    ASSERT_GT(pcm.size(), 8000u) << vowels[v];
    const std::vector<Vowels> track = lipsync_track(pcm.data(), pcm.size(), frame_count(pcm.size()));
    int voiced = 0, right = 0;
    for (const Vowels& f : track)
      if (open(f) > 0.3f) {
        ++voiced;
        right += argmax(f) == v;
      }
    std::printf("lip sync: %c: %d of %d open frames show it\n", names[v], right, voiced);
    EXPECT_GT(voiced, 15) << names[v] << ": the mouth hardly opened";
    EXPECT_GT(right, voiced * 7 / 10) << names[v] << ": " << right << " of " << voiced << " open frames show it";
  }
}

TEST(LipSync, SilenceAndHissKeepTheMouthShut) {
  std::vector<float> silence(16000 * 2, 0.0f);
  for (const Vowels& f : lipsync_track(silence.data(), silence.size(), 60)) EXPECT_LT(open(f), 1e-6f);
  // A quiet room: white noise at -60 dBFS, steady. Nothing to say, nothing to show.
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0.0f, 1e-3f);
  for (float& s : silence) s = n(rng);
  const std::vector<Vowels> t = lipsync_track(silence.data(), silence.size(), 60);
  for (size_t f = 15; f < t.size(); ++f) EXPECT_LT(open(t[f]), 0.05f) << f;
}

TEST(LipSync, AQuietMicrophoneStillMovesTheMouth) {
  if (!have_espeak()) GTEST_SKIP() << "espeak-ng not installed (make test installs it)";
  std::vector<float> pcm = speak("あああああ");
  ASSERT_FALSE(pcm.empty());
  // 25 dB quieter, after a second of a quiet room for the floor to settle on.
  std::vector<float> quiet(16000, 0.0f);
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0.0f, 2e-4f);
  for (float& s : quiet) s = n(rng);
  for (float s : pcm) quiet.push_back(s * 0.056f + n(rng));
  const std::vector<Vowels> t = lipsync_track(quiet.data(), quiet.size(), frame_count(quiet.size()));
  float most = 0;
  int a = 0, voiced = 0;
  for (const Vowels& f : t)
    if (open(f) > 0.3f) ++voiced, a += argmax(f) == 0;
  for (const Vowels& f : t) most = std::max(most, open(f));
  EXPECT_GT(most, 0.6f);
  EXPECT_GT(a, voiced * 7 / 10);
}

TEST(LipSync, LiveMouthOpensWithinTwoFramesOfTheVoice) {
  if (!have_espeak()) GTEST_SKIP() << "espeak-ng not installed (make test installs it)";
  const std::vector<float> voice = speak("あああ");
  ASSERT_FALSE(voice.empty());
  std::vector<float> pcm(8000, 0.0f);  // half a second of silence first
  pcm.insert(pcm.end(), voice.begin(), voice.end());
  size_t onset = 8000;
  while (onset < pcm.size() && std::abs(pcm[onset]) < 0.02f) ++onset;
  ASSERT_LT(onset, pcm.size());
  // As the tick thread sees it: 5 ms chunks drained, the mouth taken after each.
  LipSync ls;
  size_t opened = pcm.size();
  for (size_t i = 0; i < pcm.size(); i += 80) {
    const size_t k = std::min<size_t>(80, pcm.size() - i);
    ls.push(pcm.data() + i, k);
    const Vowels m = ls.update();
    if (i + k <= onset) EXPECT_LT(open(m), 0.05f) << "opened before the voice, at sample " << i;
    if (i + k > onset && open(m) > 0.3f) {
      opened = i + k;
      break;
    }
  }
  const double ms = (static_cast<double>(opened) - static_cast<double>(onset)) / 16.0;
  std::printf("lip sync: live mouth open %.1f ms after the voice began\n", ms);
  EXPECT_LT(ms, 66.7) << "the mouth opened " << ms << " ms after the voice began";
}

TEST(Face, BlinksEveryFewSecondsQuickly) {
  Blinker b(11);
  int blinks = 0;
  double closed_since = -1;
  std::vector<double> durations;
  float hi = 0, lo = 1;
  for (int i = 0; i <= 120 * 1000; ++i) {  // 120 s at 1 kHz
    const double t = i / 1000.0;
    const float w = b.at(t);
    hi = std::max(hi, w);
    lo = std::min(lo, w);
    if (w > 0.5f && closed_since < 0) closed_since = t, ++blinks;
    if (w <= 0.5f && closed_since >= 0) durations.push_back(t - closed_since), closed_since = -1;
  }
  EXPECT_EQ(hi, 1.0f);
  EXPECT_EQ(lo, 0.0f);
  EXPECT_GE(blinks, 120 / 7);
  EXPECT_LE(blinks, 120 / 2);
  for (double d : durations) {
    EXPECT_GT(d, 0.05);
    EXPECT_LT(d, 0.2);
  }
  // Other seeds, other times: two avatars side by side do not blink in step.
  Blinker c(12);
  int same = 0;
  for (int i = 0; i < 60 * 100; ++i) same += (b.at(120 + i / 100.0) > 0.5f) && (c.at(120 + i / 100.0) > 0.5f);
  EXPECT_LT(same, 10);
}

TEST(Face, EmotionShowsThroughItsPresetAndEasesWhenItChanges) {
  FaceAnimator a(1);
  const Vowels mouth{};
  FaceWeights f;
  for (int i = 0; i <= 30; ++i) f = a.face(i / 30.0, mouth, "happy");
  EXPECT_NEAR(f[FacePreset::Joy], 0.5f, 0.02f);
  EXPECT_EQ(f[FacePreset::Sorrow], 0.0f);
  f = a.face(1.0 + 1 / 30.0, mouth, "sad");
  EXPECT_GT(f[FacePreset::Joy], 0.3f) << "no jump: it eases";
  for (int i = 2; i <= 60; ++i) f = a.face(1.0 + i / 30.0, mouth, "sad");
  EXPECT_LT(f[FacePreset::Joy], 0.02f);
  EXPECT_NEAR(f[FacePreset::Sorrow], 0.5f, 0.02f);
  for (int i = 0; i < 60; ++i) f = a.face(3.0 + i / 30.0, mouth, "neutral");
  EXPECT_LT(f[FacePreset::Sorrow], 0.02f);
}

TEST(Face, OfflinePipelinePublishesTheMouthInTimeWithTheSpeech) {
  if (!have_espeak()) GTEST_SKIP() << "espeak-ng not installed (make test installs it)";
  const std::vector<float> voice = speak("あいうえお");
  ASSERT_FALSE(voice.empty());
  std::vector<float> pcm(16000, 0.0f);  // one second of silence, then the vowels
  pcm.insert(pcm.end(), voice.begin(), voice.end());
  size_t onset = 16000;
  while (onset < pcm.size() && std::abs(pcm[onset]) < 0.02f) ++onset;
  PipelineOptions o;
  o.threads = 1;
  o.sampler.steps = 2;
  Pipeline p(test::tiny_model(), o);
  p.feed_audio(pcm.data(), pcm.size());
  p.finish();
  TimedPose tp;
  int64_t first_open = -1;
  int64_t frames = 0;
  std::vector<int> shown(5, 0);
  while (p.poll_pose(tp)) {
    ++frames;
    ASSERT_TRUE(tp.face.valid);
    for (float w : tp.face.w) ASSERT_TRUE(w >= 0.0f && w <= 1.0f);
    if (tp.face.mouth_open() > 0.3f) {
      if (first_open < 0) first_open = tp.frame;
      Vowels v;
      for (int i = 0; i < 5; ++i) v[static_cast<size_t>(i)] = tp.face.w[static_cast<size_t>(i)];
      ++shown[static_cast<size_t>(argmax(v))];
    }
  }
  EXPECT_EQ(frames, frame_count(pcm.size()));
  ASSERT_GE(first_open, 0);
  const double onset_frame = onset / (16000.0 / 30.0);
  std::printf("lip sync: offline mouth opens at frame %lld, voice at %.1f; vowels shown A %d I %d U %d E %d O %d\n",
              static_cast<long long>(first_open), onset_frame, shown[0], shown[1], shown[2], shown[3], shown[4]);
  EXPECT_NEAR(static_cast<double>(first_open), onset_frame, 2.0) << "the mouth is not in time with the speech";
  // Each of the five vowels spoken is shown on some frames.
  for (int v = 0; v < 5; ++v) EXPECT_GT(shown[static_cast<size_t>(v)], 0) << "vowel " << v;
}
