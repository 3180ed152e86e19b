// A captured skeleton in its own layout (BVH, SMPL-X, ZEGGS 9-joint ...) and its motion, and the
// conversion onto the canonical skeleton: a bone map (given per source, or found from bone-name
// conventions) plus a rest-pose alignment, so A-pose vs T-pose rigs and rigs whose bone axes
// differ (Maya joint orients, mirrored left/right axes) give the same canonical motion.
#pragma once
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "runtime/motion/clip.h"

namespace motus {

struct SourceSkeleton {
  std::vector<std::string> names;
  std::vector<int> parents;                         // -1 for a root
  std::vector<glm::dvec3> offsets;                  // rest offset in the parent's frame (source units)
  std::vector<std::optional<glm::dvec3>> end_sites;  // BVH End Site offsets
  int size() const { return static_cast<int>(names.size()); }
};

struct SourceMotion {
  double fps = 30.0;
  int frames = 0;
  std::vector<glm::dquat> local;         // frames x joints, local rotations
  std::vector<glm::dvec3> translation;   // frames x joints, local translations (offset when no channels)
};

// canonical bone -> source joint (-1 unmapped)
using BoneMap = std::array<int, kCanonicalBones>;

// Maps source joints to canonical bones by name conventions (Mixamo "mixamorig:", Reallusion
// "CC_Base_", "b_"/"joint_" prefixes, Left/Right/L/R/_l/_r sides, SMPL and CMU names) and by the
// hierarchy (spine joints between Hips and Neck); where the names leave a required bone out, by
// the skeleton's shape (skeleton_structure.h: its rest, or `motion`'s first frame; `up_axis` /
// `up_sign` as in ConvertOptions). Throws InputError naming `source` and listing the required
// bones (Hips, Spine, Head, both UpperArm/LowerArm/Hand) neither way found.
BoneMap auto_map_bones(const SourceSkeleton& skel, const std::string& source, int up_axis = 1, int up_sign = 1,
                       const SourceMotion* motion = nullptr);

struct ConvertOptions {
  // Which source axis is up (0 = X, 1 = Y, 2 = Z; sign by `up_sign`). BVH is Y-up by convention.
  int up_axis = 1;
  int up_sign = 1;
  // Set each bone's twist from the motion (hinge axes of elbows and knees; whole quarter turns
  // of rig axis offset elsewhere), see align_twists in source_skeleton.cpp; off for a skeleton
  // that already is the canonical one (a motus export read back).
  bool snap_twists = true;
};

// Converts motion on `skel` to the canonical skeleton. Root translation is scaled by the ratio of
// canonical to source leg length (or spine length without legs), which also absorbs the unit
// (cm, m, inches). Parts whose bones are not mapped are marked missing.
MotionClip to_canonical(const SourceSkeleton& skel, const SourceMotion& motion, const BoneMap& map,
                        const ConvertOptions& opt, const std::string& source);

// Bone-direction agreement between a source motion and its canonical conversion, by forward
// kinematics on both sides: for every canonical bone with a mapped end, the angle between the
// canonical segment and the source segment it stands for, in degrees.
struct DirectionCheck {
  double max_degrees = 0.0, mean_degrees = 0.0;
  std::string worst_bone;
  int segments = 0;
};
DirectionCheck check_directions(const SourceSkeleton& skel, const SourceMotion& motion, const BoneMap& map,
                                const MotionClip& clip, const ConvertOptions& opt);

}  // namespace motus
