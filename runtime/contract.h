// What a model file and this runtime must agree on (training/EXPORT.md): the speech features
// (their version, width and frame rate) and the motion representation. Each value is owned here:
// runtime/stream/features.h and runtime/motion/representation.h use these, and the model loader
// refuses a file that records another (runtime/model/model.cpp), naming the field and both values.
#pragma once

namespace motus {

// Bumped whenever any feature value changes (runtime/stream/FEATURES.md).
inline constexpr int kFeaturesVersion = 1;
inline constexpr int kFeatureDim = 109;  // values per feature frame
inline constexpr int kFeatureFps = 30;   // feature and motion frames per second
// Bumped whenever the motion representation's columns change (runtime/motion/representation.h).
inline constexpr int kRepresentationVersion = 1;

}  // namespace motus
