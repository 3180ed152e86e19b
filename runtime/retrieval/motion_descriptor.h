// What motion is matched on: the hips-relative positions of the evaluation bones in the root's
// heading frame (the joints the FGD autoencoder and the GENEA proxies score,
// training/motus_train/fgd.py EVAL_BONES and eval_positions), and their velocities. Computed from
// representation rows, so generated motion, capture and the library meet in one space.
#pragma once
#include <array>
#include <vector>

#include "runtime/motion/representation.h"

namespace motus {

inline constexpr std::array<const char*, 11> kEvalBones = {
    "Spine",        "Chest",         "UpperChest",    "LeftShoulder", "LeftUpperArm", "LeftLowerArm",
    "LeftHand",     "RightShoulder", "RightUpperArm", "RightLowerArm", "RightHand"};
inline constexpr int kEvalJoints = static_cast<int>(kEvalBones.size());
// Per frame: kEvalJoints positions (m), then their velocities (m/s), x y z each.
inline constexpr int kMotionDescriptorDim = 2 * 3 * kEvalJoints;  // 66

// frames x kEvalJoints x 3 positions relative to the Hips, in the heading frame (Hips at
// (0, height, 0) facing +Z), as motus_train.fgd.eval_positions computes them.
std::vector<float> eval_positions(const float* rep, int frames);

// frames x kMotionDescriptorDim: eval_positions, then backward-difference velocities times fps
// (frame 0 repeats frame 1's, as the representation's own velocity columns do).
std::vector<float> motion_descriptors(const float* rep, int frames, double fps);

}  // namespace motus
