// The retrieval baselines `motus eval` scores beside the model, from the library: a random clip of
// real capture, and speech nearest neighbour (each 60-frame speech window every 30 frames replaced
// by the motion under the nearest speech window of the library, cross-faded). They follow
// training/motus_train/eval.py's random_clip / nearest_neighbour / baseline_crossfade, with the
// library's speech scale instead of the model's feature statistics.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/retrieval/library.h"

namespace motus {

struct BaselineScope {
  std::string speaker;        // empty: every speaker
  std::vector<int> exclude;   // take indices (the reference's take and its mirror)
};

// frames x kRepDim: a take chosen at random (seeded), looped to length, from a random start.
// InputError when no take is in scope.
std::vector<float> random_clip_baseline(const Library& lib, int frames, const BaselineScope& scope, uint64_t seed);

// frames x kRepDim from `features` (frames x kFeatureDim). InputError when no take in scope has
// speech as long as one segment.
std::vector<float> speech_nearest_neighbour(const Library& lib, const float* features, int frames,
                                            const BaselineScope& scope, int segment = 60, int hop = 30);

}  // namespace motus
