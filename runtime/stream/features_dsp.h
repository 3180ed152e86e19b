// Per-frame building blocks of the speech features (definitions in FEATURES.md). Internal to
// the extractor; each frame is computed from its own samples only, so results never depend on
// how the stream was chunked.
#pragma once
#include <array>
#include <cstddef>
#include <vector>

namespace motus::features_detail {

inline constexpr int kWin = 400;        // 25 ms analysis window (periodic Hann)
inline constexpr int kFft = 512;        // FFT size for the spectrum
inline constexpr int kBins = kFft / 2 + 1;
inline constexpr int kPitchWin = 512;   // YIN integration window (32 ms)
inline constexpr int kTauMin = 32;      // 500 Hz
inline constexpr int kTauMax = 320;     // 50 Hz
inline constexpr int kPitchSeg = kPitchWin + kTauMax;  // 832 samples per pitch analysis
inline constexpr int kPitchFft = 1024;  // >= kPitchSeg, so the correlation never wraps
// Pitch segment [c - kPitchBack, c - kPitchBack + kPitchSeg) around frame centre c: chosen so a
// 100 Hz period is centred on c.
inline constexpr int kPitchBack = 336;
inline constexpr int kLookback = kPitchBack;                  // >= kWin/2
inline constexpr int kLookahead = kPitchSeg - kPitchBack;     // 496 >= kWin/2
inline constexpr double kYinThreshold = 0.15;
inline constexpr double kSilenceMeanSquare = 1e-8;  // -80 dBFS: below it a frame is unvoiced

// Slaney-style mel filterbank (as librosa.filters.mel with htk=False, norm="slaney"), stored
// sparsely: band m covers bins [first[m], first[m] + weights[m].size()).
struct MelBank {
  std::vector<int> first;
  std::vector<std::vector<double>> weights;
};
MelBank make_mel_bank(int bands, int fft, double rate, double fmin, double fmax);

// Orthonormal DCT-II matrix, rows = coefficients, cols = inputs.
std::vector<double> make_dct_ortho(int coeffs, int inputs);

// Periodic Hann window of length n.
std::vector<double> make_hann_periodic(int n);

struct PitchResult {
  double f0_hz = 0;     // estimated fundamental (valid even when unvoiced)
  double voicing = 0;   // in [0, 1]
  bool voiced = false;
};

// YIN on one segment of kPitchSeg samples, using FFTW for the correlation. Owns its buffers
// and plans (the FFTW planner is serialised internally).
class YinPitch {
 public:
  YinPitch();
  ~YinPitch();
  YinPitch(const YinPitch&) = delete;
  YinPitch& operator=(const YinPitch&) = delete;
  PitchResult analyse(const float* seg);

 private:
  double* a_ = nullptr;   // window, zero padded to kPitchFft
  double* s_ = nullptr;   // whole segment, zero padded
  double* r_ = nullptr;   // correlation out
  void* fa_ = nullptr;    // fftw_complex spectra
  void* fs_ = nullptr;
  void* plan_a_ = nullptr;
  void* plan_s_ = nullptr;
  void* plan_inv_ = nullptr;
  std::array<double, kPitchSeg + 1> prefix_{};
  std::array<double, kTauMax + 1> cmnd_{};
};

// Power spectrum of one kWin window (Hann applied here), FFT size kFft.
class PowerSpectrum {
 public:
  PowerSpectrum();
  ~PowerSpectrum();
  PowerSpectrum(const PowerSpectrum&) = delete;
  PowerSpectrum& operator=(const PowerSpectrum&) = delete;
  // Writes kBins powers |X_k|^2.
  void compute(const float* win, double* power);

 private:
  std::vector<double> hann_;
  double* in_ = nullptr;
  void* out_ = nullptr;
  void* plan_ = nullptr;
};

}  // namespace motus::features_detail
