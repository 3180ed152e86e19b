// Lip sync from the speech signal: the five VRM vowel shapes (A, I, U, E, O) with weights that
// follow the voice. Openness comes from the level against an adaptive noise floor and peak (so
// the microphone's gain does not matter), the vowel from the first two formants (LPC, order 18,
// on 30 ms windows), softly assigned to the nearest vowel prototypes in log-frequency, and at
// most two vowels shown at once (the second capped), since a blend of all five reads as "A".
// The consonants the lips make come from the window's spectrum (mouth_cues.h): a nasal murmur,
// a voice bar or a stop's gap close the mouth (/m b p/), frication narrows it (/f v/ to a slit,
// sibilants to the teeth), each shown with the vowel shapes alone so that every receiver of the
// five presets sees it (docs/face.md). It runs
// on the audio itself, not on the body's model windows: live, each published pose carries the
// mouth for the newest 30 ms of speech (the listener hears the voice now, so the lips must not
// trail it by the body's playout delay); offline, the window is centred on each frame's time.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <vector>

#include "runtime/motion/face_weights.h"

namespace motus {

using Vowels = std::array<float, 5>;  // A, I, U, E, O

// What the lips are doing in a window.
enum class Articulation : uint8_t { kRest, kVowel, kClosed, kLabiodental, kSibilant };

// The mouth at one step: the vowel weights, how loud the speech is (0 at the speech gate, 1 at
// the speaker's recent peak: the blinks keep out of loud syllables) and the articulation.
struct MouthState {
  Vowels vowels{};
  float loudness = 0;
  // The loudest of the next few frames (offline, where the speech ahead is known: a blink is not
  // begun into a syllable about to start); live, the loudness now.
  float loudness_ahead = 0;
  Articulation shape = Articulation::kRest;
  double capture_time = std::numeric_limits<double>::quiet_NaN();  // live: FaceWeights::mouth_capture_time
};

// What a frame (or a live tick) shows of the 10 ms steps inside it: the most closed moment when
// the lips closed there (a /p b m/ lasts 50-100 ms and must not fall between two frames), else
// the step nearest the frame's time; the loudness is the loudest step's.
class StepGather {
 public:
  void add(const MouthState& s, double distance);  // distance from the frame's time (smaller wins)
  bool empty() const { return !any_; }
  MouthState pick() const;
  void clear() { *this = StepGather(); }

 private:
  bool any_ = false, closure_ = false;
  MouthState nearest_, closed_;
  double nearest_d_ = 0;
  float closed_total_ = 0, loudest_ = 0;
};

class LipSync {
 public:
  static constexpr int kWindow = 480;  // 30 ms at 16 kHz
  static constexpr int kHop = 160;     // one step every 10 ms, on a grid of the stream's samples

  // Live: mono 16 kHz samples in order, any chunk size.
  void push(const float* pcm, size_t n);
  // Live: steps over every grid window the samples since the last call completed, and returns
  // what they show (StepGather: a closure among them, else the newest); state() is that.
  Vowels update();
  // Samples from the end of the newest window update() analysed to the newest sample pushed.
  int64_t lag_samples() const { return pushed_ - last_end_; }

  // One analysis step over `window` (kWindow samples), `step_samples` after the previous one.
  Vowels step(const float* window, double step_samples);
  // The last step's state (its vowels are what step() returned), or update()'s pick.
  const MouthState& state() const { return state_; }

 private:
  static constexpr int kRing = 2048;  // what update() can reach back to: 128 ms
  std::array<float, kRing> ring_{};
  int64_t pushed_ = 0, next_end_ = kHop, last_end_ = 0;
  float floor_db_ = -70.0f, peak_db_ = -45.0f;  // the first speech sets the peak
  Vowels shape_{0.2f, 0.2f, 0.2f, 0.2f, 0.2f};  // the last vowel distribution heard
  Vowels out_{};
  MouthState state_;
  float vowel_db_ = -120.0f, vowel_mol_ = 0.0f;  // the recent loudest vowel: level, mid over low
  float since_vowel_ = 10.0f;                     // seconds since an open vowel
};

// Offline, as the samples arrive: the same 10 ms steps on the same grid as live, and frame f shows
// those centred within half a frame of its time f / 30 s (StepGather), so the mouth lines up with
// the speech in a video. Holds a window of samples and a few frames, whatever the speech's length.
class LipTrack {
 public:
  void push(const float* pcm, size_t n);
  void finish() { done_ = true; }  // windows past the end of the speech are padded with silence
  // Frame f's mouth (f non-decreasing between calls); false while its window, or that of the
  // frame kAhead on (its loudness_ahead looks that far), is incomplete.
  bool get(int64_t f, Vowels& out);
  bool get(int64_t f, MouthState& out);
  static constexpr int kAhead = 8;  // 270 ms: longer than a blink

 private:
  void advance(int64_t upto);  // completes frames up to `upto` as far as the samples reach
  std::vector<float> buf_;  // samples from buf_first_ on
  int64_t buf_first_ = 0, total_ = 0, next_ = 0;  // next_: the next frame to complete
  int64_t step_end_ = 0;    // the end sample of the next step's window
  bool done_ = false;
  std::deque<MouthState> done_frames_;  // frames next_ - size() .. next_ - 1
  StepGather gather_;       // the steps of frame next_ so far
  LipSync ls_;
};

// The whole speech at once: the mouth at each of `frames` 30 fps frames (LipTrack).
std::vector<Vowels> lipsync_track(const float* pcm16k, size_t n, int64_t frames);
std::vector<MouthState> mouth_track(const float* pcm16k, size_t n, int64_t frames);

// At most two vowels, the second at most kSecondVowelCap of the first, the total at most 1.
Vowels two_vowels(const Vowels& v);
inline constexpr float kSecondVowelCap = 0.5f;

// First two formants (Hz) of a window, or false when none are found (silence, noise).
bool formants(const float* window, int n, float& f1, float& f2);

}  // namespace motus
