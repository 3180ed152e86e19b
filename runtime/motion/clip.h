// Motion on the canonical skeleton: what importers produce, the representation encodes, the
// model's output decodes to, and renderers, the VMC sender and the BVH writer consume.
#pragma once
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "runtime/motion/skeleton.h"

namespace motus {

// One frame: the root (Hips) world position in metres and every canonical bone's local rotation
// relative to its T-pose rest (identity = rest). rotations[0] is the Hips' world orientation.
struct Pose {
  glm::vec3 root_position{0.0f};
  std::vector<glm::quat> rotations;  // kCanonicalBones entries, canonical bone order
};

struct ClipMeta {
  std::string source;     // dataset: "beat2", "zeggs", "bandai", "cmu", "bvh", "generated", ...
  std::string file;       // the file it came from
  std::string licence;    // e.g. "CC BY-NC 4.0"
  std::string speaker;    // speaker / performer name, empty if unknown
  int identity = -1;      // speaker identity id, -1 unknown
  std::string emotion;    // emotion or style label, empty if unknown
  int emotion_id = -1;    // -1 unknown
};

struct MotionClip {
  double fps = 30.0;
  std::vector<glm::vec3> root_positions;  // T
  std::vector<glm::quat> rotations;       // T x kCanonicalBones, row-major by frame
  // Parts the source really captured. Bones of a missing part hold identity rotations, which
  // mean "unknown", never data: losses and metrics must skip them.
  PartMask parts = kAllParts;
  ClipMeta meta;

  int frames() const { return static_cast<int>(root_positions.size()); }
  double seconds() const { return fps > 0 ? frames() / fps : 0.0; }
  glm::quat& rot(int frame, int bone) { return rotations[static_cast<size_t>(frame) * kCanonicalBones + bone]; }
  const glm::quat& rot(int frame, int bone) const {
    return rotations[static_cast<size_t>(frame) * kCanonicalBones + bone];
  }
  // Grows (or shrinks) to `frames` frames; new frames are the rest pose at the origin.
  void resize(int frames) {
    root_positions.resize(frames, glm::vec3(0.0f));
    rotations.resize(static_cast<size_t>(frames) * kCanonicalBones, glm::quat(1, 0, 0, 0));
  }
  Pose pose(int frame) const {
    Pose p;
    p.root_position = root_positions[frame];
    p.rotations.assign(rotations.begin() + static_cast<size_t>(frame) * kCanonicalBones,
                       rotations.begin() + static_cast<size_t>(frame + 1) * kCanonicalBones);
    return p;
  }
  void set_pose(int frame, const Pose& p) {
    root_positions[frame] = p.root_position;
    std::copy(p.rotations.begin(), p.rotations.end(), rotations.begin() + static_cast<size_t>(frame) * kCanonicalBones);
  }
};

}  // namespace motus
