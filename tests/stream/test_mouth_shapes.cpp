// The mouth test set (mouth_test_set.h): espeak-ng's "pa" and "ma" trains close the lips between
// syllables and open them on each, a pause rests them, /f/ and /s/ narrow them, offline (the
// frame-centred track render uses) and live (the newest window, as the tick sees it).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "runtime/stream/features.h"
#include "runtime/stream/mouth_cues.h"
#include "tests/stream/mouth_test_set.h"

using namespace motus;
using namespace motus::test;

namespace {

// The live mouth at each 30 fps frame: samples pushed in 10 ms chunks, the mouth taken once a
// frame, as the motion tick does (its window ends at the frame's time).
std::vector<Vowels> live_track(const std::vector<float>& pcm) {
  LipSync ls;
  std::vector<Vowels> out;
  size_t pushed = 0;
  const int64_t frames = frame_count(static_cast<int64_t>(pcm.size()));
  for (int64_t f = 0; f < frames; ++f) {
    // The frame's centre plus half a window: the newest window is centred where offline's is.
    const size_t upto = std::min(pcm.size(), static_cast<size_t>(std::llround(f * 16000.0 / 30.0)) + LipSync::kWindow / 2);
    while (pushed < upto) {
      const size_t k = std::min<size_t>(160, upto - pushed);
      ls.push(pcm.data() + pushed, k);
      pushed += k;
    }
    out.push_back(ls.update());
  }
  return out;
}

void expect_train(const char* what, const std::vector<float>& pcm, const std::vector<Vowels>& mouth) {
  const TrainScore r = score_train(pcm, mouth);
  std::string mins;
  for (float m : r.closure_min) mins += " " + std::to_string(m).substr(0, 4);
  std::printf("mouth set: %s: %d syllables, %d opened > 0.5; %d of %d closures < 0.1 (lowest:%s)\n", what, r.syllables,
              r.opened, r.closed, r.closures, mins.c_str());
  EXPECT_EQ(r.syllables, 10) << what << ": the sound itself should have ten vowels";
  EXPECT_GE(r.opened, r.syllables - 1) << what;
  EXPECT_GE(r.closed * 10, r.closures * 8) << what << ": " << r.closed << " of " << r.closures << " closures";
}

}  // namespace

TEST(MouthSet, PaAndMaTrainsCloseBetweenSyllables) {
  if (!have_espeak()) GTEST_SKIP() << "espeak-ng not installed (make test installs it)";
  for (const char* c : {"p", "m", "b"}) {
    const std::vector<float> pcm = espeak(train(c, 10));
    ASSERT_GT(pcm.size(), 16000u) << c;
    const std::string name = std::string(c) + "a offline";
    expect_train(name.c_str(), pcm, lipsync_track(pcm.data(), pcm.size(), frame_count(static_cast<int64_t>(pcm.size()))));
    expect_train((std::string(c) + "a live").c_str(), pcm, live_track(pcm));
  }
}

TEST(MouthSet, APauseRestsTheMouth) {
  if (!have_espeak()) GTEST_SKIP() << "espeak-ng not installed (make test installs it)";
  std::vector<float> pcm = espeak(train("m", 4));
  ASSERT_FALSE(pcm.empty());
  const size_t pause_at = pcm.size();
  pcm.resize(pcm.size() + 16000, 0.0f);
  const std::vector<float> more = espeak(train("p", 4));
  pcm.insert(pcm.end(), more.begin(), more.end());
  for (bool live : {false, true}) {
    const std::vector<Vowels> m = live ? live_track(pcm) : lipsync_track(pcm.data(), pcm.size(), frame_count(static_cast<int64_t>(pcm.size())));
    // The second of silence, less the 150 ms the lips take to settle after the last syllable.
    const int first = static_cast<int>((pause_at + 2400) * 30 / 16000), last = static_cast<int>((pause_at + 16000) * 30 / 16000) - 1;
    float most = 0;
    for (int f = first; f <= last; ++f) most = std::max(most, total(m[static_cast<size_t>(f)]));
    std::printf("mouth set: %s: the pause's most open frame %.3f\n", live ? "live" : "offline", most);
    EXPECT_LT(most, 0.05f) << (live ? "live" : "offline");
  }
}

TEST(MouthSet, FricativesNarrowTheMouth) {
  if (!have_espeak()) GTEST_SKIP() << "espeak-ng not installed (make test installs it)";
  for (const char* c : {"f", "s", "S"}) {
    const std::vector<float> pcm = espeak(train(c, 6));
    const std::vector<MouthState> m = mouth_track(pcm.data(), pcm.size(), frame_count(static_cast<int64_t>(pcm.size())));
    const Syllables s = find_syllables(pcm);
    ASSERT_EQ(s.vowels.size(), 6u) << c;
    int narrow = 0, consonant = 0;
    float widest = 0;
    for (size_t i = 1; i < s.vowels.size(); ++i)
      for (int f = s.vowels[i - 1].second + 2; f < s.vowels[i].first - 1; ++f) {
        const MouthState& x = m[static_cast<size_t>(f)];
        ++consonant;
        widest = std::max(widest, largest(x.vowels));
        narrow += x.shape == Articulation::kLabiodental || x.shape == Articulation::kSibilant;
      }
    std::printf("mouth set: %sa: %d of %d consonant frames narrow, widest %.2f\n", c, narrow, consonant, widest);
    EXPECT_GT(narrow * 2, consonant) << c;
    EXPECT_LT(widest, 0.45f) << c << ": the mouth stays open through the consonant";
  }
}

// For tuning: every frame's cues and mouth (MOUTH_TEXT, MOUTH_VOICE, MOUTH_WPM choose the speech).
TEST(MouthSet, DISABLED_DumpCues) {
  const char* text = std::getenv("MOUTH_TEXT");
  const char* voice = std::getenv("MOUTH_VOICE");
  const char* wpm = std::getenv("MOUTH_WPM");
  for (const char* t : {text ? text : "[[pA:pA:pA:]]"}) {
    const std::vector<float> pcm = espeak(t, voice ? voice : "en", wpm ? std::atoi(wpm) : 110);
    const auto m = mouth_track(pcm.data(), pcm.size(), frame_count(static_cast<int64_t>(pcm.size())));
    std::printf("== %s\n", t);
    for (size_t f = 0; f < m.size(); ++f) {
      float w[480] = {};
      const int64_t c = std::llround(f * 16000.0 / 30.0);
      for (int i = 0; i < 480; ++i) {
        const int64_t j = c - 240 + i;
        w[i] = j >= 0 && j < static_cast<int64_t>(pcm.size()) ? pcm[static_cast<size_t>(j)] : 0.0f;
      }
      const MouthCues q = mouth_cues(w, 480);
      std::printf("%3zu db %6.1f L %6.1f M %6.1f U %6.1f H %6.1f mol %6.1f hf %6.1f | shape %d top %.2f loud %.2f\n", f, q.db,
                  q.low_db, q.mid_db, q.upper_db, q.high_db, q.mid_over_low(), q.high_over_rest(),
                  static_cast<int>(m[f].shape), largest(m[f].vowels), m[f].loudness);
    }
  }
}
