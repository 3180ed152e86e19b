// What the spectrum of one 30 ms window says about the lips, beside the formants: how loud it
// is and where its energy lies (80-400 Hz, 400-2500 Hz, 2500-4000 Hz, 4000-7800 Hz). Closed lips
// leave a nasal murmur (/m/: a low resonance, almost nothing above it) or a voice bar (/b/), and
// a stop's gap; fricatives spread their energy flat and high, sibilants (/s z sh/) put it highest.
// Causal: the window alone decides.
#pragma once

namespace motus {

struct MouthCues {
  float db = -120;        // level, dBFS (mean square)
  float low_db = -120;    // band levels, dB, 80-400 Hz
  float mid_db = -120;    //   400-2500 Hz
  float upper_db = -120;  //   2500-4000 Hz
  float high_db = -120;   //   4000-7800 Hz
  // The balance of the spectrum: mid over low (a vowel's F1/F2 against a nasal's murmur) and the
  // high bands over the rest (frication).
  float mid_over_low() const { return mid_db - low_db; }
  float high_over_rest() const;
};

// Cues of `n` (<= 512) samples at 16 kHz.
MouthCues mouth_cues(const float* window, int n);

}  // namespace motus
