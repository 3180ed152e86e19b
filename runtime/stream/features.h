// Streaming speech features at 30 frames per second (exact definition: FEATURES.md). The same
// extractor runs in the runtime, the CLI and the Python binding, so training and inference see
// bit-identical features. Fed in chunks of any size it gives the same frames as on the whole
// signal.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "runtime/contract.h"

namespace motus {

inline constexpr int kAudioRate = 16000;
// kFeatureFps, kFeatureDim and kFeaturesVersion are part of the model contract
// (runtime/contract.h): exported models record them and the loader refuses another.

// Layout of one frame (offsets into the 109 values).
inline constexpr int kMelOffset = 0, kMelBands = 64;
inline constexpr int kMfccOffset = 64, kMfccCount = 40;
inline constexpr int kLogEnergyIndex = 104, kPitchIndex = 105, kPitchDeltaIndex = 106, kVoicingIndex = 107;
inline constexpr int kOnsetIndex = 108;

// Centre sample of frame i: round(i * 16000 / 30), exact in integers.
inline int64_t frame_center(int64_t i) { return (i * 3200 + 3) / 6; }
// Frames for n samples: every i with i/30 s < n/16000 s, i.e. ceil(3n / 1600).
inline int64_t frame_count(int64_t n) { return n <= 0 ? 0 : (3 * n + 1599) / 1600; }

class FeatureExtractor {
 public:
  FeatureExtractor();
  ~FeatureExtractor();
  FeatureExtractor(FeatureExtractor&&) noexcept;
  FeatureExtractor& operator=(FeatureExtractor&&) noexcept;

  // Appends n samples (16 kHz mono). Throws InputError on NaN/Inf.
  void push(const float* samples, size_t n);
  // Appends every frame completed so far to `frames` (k * 109 floats, row-major); returns k.
  size_t pop(std::vector<float>& frames);
  // End of stream: the remaining frames (zero padding past the end) become available to pop().
  void finish();
  // Reset to a fresh stream.
  void reset();

  // Samples past a frame's centre needed before the frame can be emitted.
  static int lookahead_samples();
  int64_t samples_pushed() const;
  int64_t frames_emitted() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Whole-signal extraction: frame_count(n) x 109 floats, row-major.
std::vector<float> extract_features(const float* audio16k, size_t n);
// The same signal fed in chunks of `chunk` samples (popping after each): equal to
// extract_features() for every chunk size; the streaming contract tests and benches rely on it.
std::vector<float> extract_features_chunked(const float* audio16k, size_t n, size_t chunk);

}  // namespace motus
