// A synthetic gesture both retargeting tests drive their avatars with: arms down and forward,
// waving, elbows bending between 20 and 100 degrees, hips turning; smooth, so solver continuity
// and per-frame error can both be judged on it.
#pragma once

#include <cmath>
#include <string>

#include <glm/gtc/quaternion.hpp>

#include "runtime/motion/clip.h"
#include "runtime/motion/skeleton.h"

namespace motus::test {

inline Pose gesture(int t) {
  const float x = t / 30.0f;
  Pose p;
  p.root_position = {0.02f * std::sin(x), 0.98f, 0.0f};
  p.rotations.assign(kCanonicalBones, glm::quat(1, 0, 0, 0));
  p.rotations[0] = glm::angleAxis(0.2f * std::sin(0.7f * x), glm::vec3(0, 1, 0));
  p.rotations[bone_index("Spine")] = glm::angleAxis(0.1f * std::sin(1.3f * x), glm::vec3(1, 0, 0));
  for (int side = 0; side < 2; ++side) {
    const float sg = side == 0 ? 1.0f : -1.0f;
    const std::string pre = side == 0 ? "Left" : "Right";
    p.rotations[bone_index(pre + "UpperArm")] =
        glm::angleAxis(sg * (-1.0f + 0.4f * std::sin(2.0f * x + side)), glm::vec3(0, 0, 1)) *
        glm::angleAxis(sg * 0.5f * std::sin(1.5f * x), glm::vec3(0, 1, 0));
    p.rotations[bone_index(pre + "LowerArm")] =
        glm::angleAxis(sg * (1.0f + 0.7f * std::sin(2.5f * x + 0.5f * side)), glm::vec3(0, 1, 0));
    p.rotations[bone_index(pre + "Hand")] = glm::angleAxis(0.3f * std::sin(3.0f * x), glm::vec3(1, 0, 0));
  }
  return p;
}

}  // namespace motus::test
