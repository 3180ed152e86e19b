#include "runtime/motion/clip_resample.h"

#include <cmath>

#include "runtime/error.h"

namespace motus {

MotionClip resample_clip(const MotionClip& clip, double fps) {
  if (!(fps > 0)) throw InputError("resample", "frame rate must be positive");
  if (std::abs(clip.fps - fps) < 1e-9 * fps || clip.frames() == 0) {
    MotionClip same = clip;
    same.fps = fps;
    return same;
  }
  const int T = clip.frames();
  const double last = (T - 1) / clip.fps;
  const int n = static_cast<int>(std::floor(last * fps + 1e-9)) + 1;
  MotionClip out;
  out.fps = fps;
  out.parts = clip.parts;
  out.meta = clip.meta;
  out.resize(n);
  for (int i = 0; i < n; ++i) {
    const double src = i / fps * clip.fps;
    const int a = std::min(static_cast<int>(std::floor(src)), T - 1);
    const int b = std::min(a + 1, T - 1);
    const float w = static_cast<float>(src - a);
    out.root_positions[i] = glm::mix(clip.root_positions[a], clip.root_positions[b], w);
    for (int j = 0; j < kCanonicalBones; ++j) out.rot(i, j) = glm::slerp(clip.rot(a, j), clip.rot(b, j), w);
  }
  return out;
}

}  // namespace motus
