// The mouth test set: speech whose answer is known, spoken by espeak-ng from phonemes ([[...]]
// input, English voice) at a slow rate, and the answer read from the sound itself, not from the
// lip sync: a syllable's vowel is where the 500-1500 Hz band (the F1 of /a/) is within 12 dB of
// the train's loudest, its consonant the stretch between two vowels. Used by the C++ tests; the
// Python tests (live over VMC, offline in render) apply the same rules (tests/python/mouth_set.py).
#pragma once
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include "runtime/io/audio_io.h"
#include "runtime/stream/lipsync.h"

namespace motus::test {

inline bool have_espeak() { return std::system("espeak-ng --version >/dev/null 2>&1") == 0; }

// espeak-ng reading `text` with `voice` at `wpm`, as 16 kHz samples (empty on failure).
inline std::vector<float> espeak(const std::string& text, const std::string& voice = "en", int wpm = 110) {
  static int n = 0;
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("motus_mouth_" + std::to_string(::getpid()) + "_" + std::to_string(n++) + ".wav")).string();
  const std::string cmd = "espeak-ng -v " + voice + " -s " + std::to_string(wpm) + " -w '" + path + "' '" + text + "' 2>/dev/null";
  if (std::system(cmd.c_str()) != 0) return {};
  std::vector<float> pcm = load_audio_16k(path);
  std::filesystem::remove(path);
  return pcm;
}

// `n` syllables of consonant `c` and the vowel /A:/, one breath: "[[pA:pA:...]]".
inline std::string train(const std::string& c, int n) {
  std::string s = "[[";
  for (int i = 0; i < n; ++i) s += c + "A:";
  return s + "]]";
}

inline float largest(const Vowels& v) { return *std::max_element(v.begin(), v.end()); }
inline float total(const Vowels& v) { return v[0] + v[1] + v[2] + v[3] + v[4]; }

// Per 30 fps frame (centred on f/30 s, 30 ms), the level of the 500-1500 Hz band, dB.
inline std::vector<float> vowel_band_db(const std::vector<float>& pcm) {
  const int win = 480;
  const int64_t frames = (3 * static_cast<int64_t>(pcm.size()) + 1599) / 1600;
  std::vector<float> out(static_cast<size_t>(frames));
  for (int64_t f = 0; f < frames; ++f) {
    const int64_t c = std::llround(f * 16000.0 / 30.0);
    double e = 0;
    for (int k = 16; k <= 48; ++k) {  // 500..1500 Hz in 33.3 Hz bins of the 480-sample window
      std::complex<double> s = 0;
      for (int i = 0; i < win; ++i) {
        const int64_t j = c - win / 2 + i;
        const double x = j >= 0 && j < static_cast<int64_t>(pcm.size()) ? pcm[static_cast<size_t>(j)] : 0.0;
        s += x * (0.5 - 0.5 * std::cos(2 * M_PI * i / (win - 1))) * std::polar(1.0, -2 * M_PI * k * i / win);
      }
      e += std::norm(s);
    }
    out[static_cast<size_t>(f)] = static_cast<float>(10 * std::log10(e + 1e-12));
  }
  return out;
}

struct Syllables {
  std::vector<std::pair<int, int>> vowels;  // [first, last] frame of each vowel
};

// The vowels of a train: runs of frames within 12 dB of the loudest band level.
inline Syllables find_syllables(const std::vector<float>& pcm) {
  const std::vector<float> band = vowel_band_db(pcm);
  const float top = *std::max_element(band.begin(), band.end());
  Syllables s;
  int start = -1;
  for (int f = 0; f <= static_cast<int>(band.size()); ++f) {
    const bool v = f < static_cast<int>(band.size()) && band[static_cast<size_t>(f)] > top - 12.0f;
    if (v && start < 0) start = f;
    if (!v && start >= 0) {
      s.vowels.push_back({start, f - 1});
      start = -1;
    }
  }
  return s;
}

struct TrainScore {
  int syllables = 0;     // vowels found in the sound
  int opened = 0;        // ... whose largest vowel weight rose above 0.5
  int closures = 0;      // consonants between two vowels
  int closed = 0;        // ... where the largest vowel weight fell below 0.1
  std::vector<float> closure_min;  // that lowest weight, per consonant
};

// Scores a mouth track (one Vowels per 30 fps frame) against the train's own syllables.
inline TrainScore score_train(const std::vector<float>& pcm, const std::vector<Vowels>& mouth) {
  const Syllables s = find_syllables(pcm);
  TrainScore r;
  r.syllables = static_cast<int>(s.vowels.size());
  auto at = [&](int f) { return f >= 0 && f < static_cast<int>(mouth.size()) ? largest(mouth[static_cast<size_t>(f)]) : 0.0f; };
  for (size_t i = 0; i < s.vowels.size(); ++i) {
    float hi = 0;
    for (int f = s.vowels[i].first; f <= s.vowels[i].second; ++f) hi = std::max(hi, at(f));
    r.opened += hi > 0.5f;
    if (i == 0) continue;
    // The consonant between the last vowel and this one, a frame either side.
    float lo = 1;
    for (int f = s.vowels[i - 1].second; f <= s.vowels[i].first; ++f) lo = std::min(lo, at(f));
    ++r.closures;
    r.closed += lo < 0.1f;
    r.closure_min.push_back(lo);
  }
  return r;
}

}  // namespace motus::test
