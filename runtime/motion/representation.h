// The model's per-frame motion representation (LMM sec. 3.3, TOMATO-like), on the canonical
// skeleton, one float row of kRepDim columns per frame. Columns are grouped by LMM body part so a
// part is one contiguous range (training masks losses by part). Layout, per part in Part order:
//   root:   [0] yaw rate of the Hips heading about +Y (rad/s), [1..2] Hips XZ velocity in the
//           current heading frame (m/s: x = character's left, z = forward), [3] Hips height (m),
//           [4..9] Hips rotation with the heading removed, 6D
//   face:   no columns yet (no canonical face channels)
//   others: 6D local rotation of each bone of the part, bones in skeleton order
// 6D = the first two columns of the rotation matrix (c0.xyz, c1.xyz), Zhou et al. 2019.
// Velocities are backward differences times fps; frame 0 repeats frame 1's (decode ignores
// them), so a clip is recovered exactly given its start (root_start) — lossless round trip.
// training/DATA.md documents the same layout; motus_train.representation is the Python twin.
#pragma once
#include <array>
#include <span>
#include <string>
#include <vector>

#include "runtime/contract.h"
#include "runtime/motion/clip.h"

namespace motus {

constexpr int kRootColumns = 10;
constexpr int kRepDim = kRootColumns + 6 * (kCanonicalBones - 1);  // 316
constexpr int kRepVersion = kRepresentationVersion;  // runtime/contract.h

struct ColumnRange {
  int begin = 0, end = 0;  // [begin, end)
  int size() const { return end - begin; }
};

struct RepLayout {
  std::array<ColumnRange, kPartCount> parts;  // per Part
  std::array<int, kCanonicalBones> rot6d;     // first column of each bone's 6D block (Hips: 4)
};
const RepLayout& rep_layout();

// Where decoding starts: the first frame's Hips XZ position and heading (rad about +Y).
struct RootStart {
  float x = 0.0f, z = 0.0f, yaw = 0.0f;
};
RootStart root_start(const MotionClip& clip);
float heading_yaw(const glm::quat& hips);  // yaw of the Hips' +Z axis projected on XZ

std::vector<float> encode(const MotionClip& clip);  // frames() x kRepDim, row-major
// `rep` holds frames x kRepDim floats; parts/meta of the result are left at their defaults.
MotionClip decode(std::span<const float> rep, int frames, double fps, const RootStart& start = {});
// The same into caller storage, for the live tick: `rep` is clip.frames() x kRepDim; `clip` keeps
// its vectors, so a clip that has held `frames` frames before is refilled without allocating.
void encode_into(const MotionClip& clip, std::span<float> rep);
void decode_into(std::span<const float> rep, int frames, double fps, const RootStart& start, MotionClip& clip);

// 6D <-> rotation, exposed for tests and the model's output post-processing.
void quat_to_6d(const glm::quat& q, float* out6);
glm::quat quat_from_6d(const float* in6);

// Per-column normalisation: x_norm = (x - mean) / std.
struct RepStats {
  std::vector<float> mean, std;  // kRepDim each
  void normalize(std::span<float> rep) const;
  void denormalize(std::span<float> rep) const;
};

}  // namespace motus
