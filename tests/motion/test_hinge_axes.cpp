// Elbows and knees are hinges: after retargeting, the forearm / shin must bend about the
// canonical hinge axis (elbow: -Y left, +Y right, forearm toward the front; knee: +X), whatever
// the source rig's joint axes. CMU's elbow axes are not axis aligned and Bandai's rig has
// Maya-style mirrored axes; both must come out on the canonical hinge.
#include <gtest/gtest.h>

#include <glm/gtx/quaternion.hpp>

#include "runtime/motion/bvh.h"

using namespace motus;

namespace {

const std::string kData = std::string(MOTUS_TEST_DATA) + "/motion/";

struct HingeStats {
  int bent = 0;              // frames bent more than 15 degrees
  double plane_dev = 0;      // worst angle between the bend plane's normal and the hinge axis
  double axis_dev = 0;       // worst angle between the whole local rotation's axis and it
};

HingeStats hinge(const MotionClip& c, const char* bone, glm::dvec3 rest_dir, glm::dvec3 axis) {
  HingeStats s;
  const int j = bone_index(bone);
  for (int t = 0; t < c.frames(); ++t) {
    const glm::dquat q(c.rot(t, j));
    const glm::dvec3 d = q * rest_dir;
    if (glm::degrees(std::acos(glm::clamp(glm::dot(d, rest_dir), -1.0, 1.0))) < 15) continue;
    ++s.bent;
    const glm::dvec3 n = glm::normalize(glm::cross(rest_dir, d));
    s.plane_dev = std::max(s.plane_dev, glm::degrees(std::acos(glm::clamp(glm::dot(n, axis), -1.0, 1.0))));
    const glm::dvec3 a = glm::normalize(glm::axis(q.w < 0 ? -q : q));
    s.axis_dev = std::max(s.axis_dev, glm::degrees(std::acos(glm::clamp(glm::dot(a, axis), -1.0, 1.0))));
  }
  return s;
}

void expect_hinges(const std::string& file, bool pure_hinge_elbows) {
  BvhData b = load_bvh(file);
  BoneMap map = auto_map_bones(b.skeleton, file);
  MotionClip c = to_canonical(b.skeleton, b.motion, map, {}, file);
  struct Case {
    const char* bone;
    glm::dvec3 dir, axis;
  } cases[] = {{"LeftLowerArm", {1, 0, 0}, {0, -1, 0}},
               {"RightLowerArm", {-1, 0, 0}, {0, 1, 0}},
               {"LeftLowerLeg", {0, -1, 0}, {1, 0, 0}},
               {"RightLowerLeg", {0, -1, 0}, {1, 0, 0}}};
  for (const Case& k : cases) {
    HingeStats s = hinge(c, k.bone, k.dir, k.axis);
    SCOPED_TRACE(file + " " + k.bone);
    EXPECT_GT(s.bent, c.frames() / 2);  // the excerpts bend these joints: the check is not vacuous
    EXPECT_LT(s.plane_dev, 5.0);
    // CMU's elbows have one degree of freedom, so the whole rotation is about the hinge.
    if (pure_hinge_elbows) {
      EXPECT_LT(s.axis_dev, 5.0);
    }
  }
  // Twist corrections turn bones about their own axes: directions still match the source.
  DirectionCheck d = check_directions(b.skeleton, b.motion, map, c, {});
  EXPECT_LT(d.max_degrees, 5.0) << d.worst_bone;
}

}  // namespace

TEST(HingeAxes, CmuElbowsAndKneesBendAboutTheCanonicalAxes) { expect_hinges(kData + "cmu_131_01_60f.bvh", true); }

TEST(HingeAxes, BandaiElbowsAndKneesBendAboutTheCanonicalAxes) {
  expect_hinges(kData + "bandai_wave-both-hands_active_001_60f.bvh", false);
}

TEST(HingeAxes, CanonicalExportKeepsItsTwists) {
  // A motus export read back is already canonical: no twist is re-estimated (round trip exact).
  MotionClip c = read_bvh(kData + "bandai_wave-both-hands_active_001_60f.bvh");
  const std::string path = ::testing::TempDir() + "motus_hinge_roundtrip.bvh";
  write_bvh(c, path);
  MotionClip d = read_bvh(path);
  std::remove(path.c_str());
  ASSERT_EQ(d.frames(), c.frames());
  double worst = 0;
  for (int t = 0; t < c.frames(); ++t)
    for (int j = 0; j < kCanonicalBones; ++j) {
      glm::dquat e = glm::inverse(glm::dquat(c.rot(t, j))) * glm::dquat(d.rot(t, j));
      worst = std::max(worst, glm::degrees(2.0 * std::asin(std::min(1.0, glm::length(glm::dvec3(e.x, e.y, e.z))))));
    }
  EXPECT_LT(worst, 1e-3);
}

// Bandai's rig turns its torso and neck joints a quarter turn about the bone (Maya orients):
// Spine +90, Chest -90 relative to it, Neck +90, Head -90. The retarget must take those rig
// offsets out, not double them: a correction of the wrong sign left each of these bones turned
// 180 degrees about itself (directions and joint positions unchanged, so only the rotations
// showed it, and a model trained on them learnt two ways of holding the neck).
glm::dvec3 bone_direction(int j) {  // the canonical rest direction: toward the (middle-finger) child
  const Skeleton& k = canonical_skeleton();
  glm::dvec3 d(0.0);
  for (int x : k.children(j))
    if (glm::length(d) == 0 || k.bones[x].name.find("MiddleProximal") != std::string::npos) d = glm::dvec3(k.bones[x].offset);
  if (glm::length(d) == 0 && k.bones[j].tip) d = glm::dvec3(*k.bones[j].tip);
  return glm::normalize(d);
}

TEST(HingeAxes, BandaiRigTwistsAreTakenOut) {
  MotionClip c = read_bvh(kData + "bandai_wave-both-hands_active_001_60f.bvh");
  for (const char* bone : {"Spine", "Chest", "UpperChest", "Neck", "Head", "LeftShoulder", "RightShoulder",
                           "LeftHand", "RightHand", "LeftFoot", "RightFoot"}) {
    const int j = bone_index(bone);
    double sx = 0, sy = 0;
    for (int t = 0; t < c.frames(); ++t) {
      const glm::dquat q(c.rot(t, j));
      const glm::dvec3 rest = bone_direction(j);
      const double twist = 2.0 * std::atan2(glm::dot(glm::dvec3(q.x, q.y, q.z), rest), q.w);
      sx += std::cos(twist), sy += std::sin(twist);
    }
    EXPECT_LT(std::abs(glm::degrees(std::atan2(sy, sx))), 45.0) << bone;
  }
}
