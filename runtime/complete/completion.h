// Masked motion completion (LMM's second half): regenerate the frames and body parts of a clip
// that a mask marks unknown, keeping the rest exactly, optionally under speech. One routine does
// every task the paper names, because they differ only in the mask:
//   in-betweening (MIn / CMI): frames inside a span unknown, kept frames on both sides;
//   prediction (MP / CMP):     frames past the clip's end unknown;
//   part completion:           some parts unknown in every frame (a capture without hands).
// The model sees the kept motion through its inpainting read-in (known ⊙ K, per frame and part)
// and the sampler clamps it at every step, so kept entries steer the generated ones and seams
// join without a cross-fade.
//
// Long requests run as a chain of windows over the clip: each window starts `context` frames
// before the first frame still unknown and carries everything fixed so far (kept, or generated
// by the window before) as its known context, so every window continues the one before it.
#pragma once
#include <cstdint>
#include <functional>
#include <vector>

#include "runtime/model/generator.h"
#include "runtime/motion/clip.h"

namespace motus {

class Model;
class ThreadPool;

struct CompletionOptions {
  SamplerSettings sampler;
  int emotion = 0, identity = 0;
  uint64_t seed = 0;
  int window = 300;   // frames per model window (the model's training length)
  int context = 60;   // frames before the first unknown frame a window carries (2 s)
  // Zero-phase low-pass on the generated entries (kept ones never change), Hz; 0 = off. The
  // CLI passes the model's smooth_hz, as `motus render` does.
  double smooth_hz = 0.0;
  // Called after each window with (frames done, frames in all), for a progress line.
  std::function<void(int, int)> progress;
};

struct CompletionStats {
  int windows = 0;           // model windows run
  int64_t generated = 0;     // frames with at least one generated part
  double model_seconds = 0;  // wall time inside the generator
};

// `clip` at the model's frame rate (30 fps; resample_clip() first). `keep` has one PartMask per
// output frame, keep.size() >= clip.frames(): frames past the clip's end are generated
// (prediction) whatever their mask says. `features` is keep.size() x 109 speech features for
// the output's timeline, or null (motion only: the model's empty-speech token). Returns a clip
// of keep.size() frames at the same rate: kept parts of kept frames are the input's values bit
// for bit; a generated root is corrected so that it rejoins the kept root after a gap. Throws
// InputError when the request is inconsistent (nothing to generate, wrong sizes).
MotionClip complete_motion(const Model& model, ThreadPool& pool, const MotionClip& clip,
                           const std::vector<PartMask>& keep, const float* features,
                           const CompletionOptions& options, CompletionStats* stats = nullptr);

// Parts the capture did not record: what the importer marked missing, and any part whose bones
// sit exactly at rest in every frame (a canonical BVH written from a partial source carries
// identity rotations there). Parts without motion channels (face) are never listed.
PartMask missing_parts(const MotionClip& clip);

// Whether part `p` has columns in the motion representation (face has none yet).
bool part_has_channels(Part p);

}  // namespace motus
