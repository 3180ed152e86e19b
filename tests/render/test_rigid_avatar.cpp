// Rigid avatars: the shared VRM 1.0 debug robot has no skin at all, only a box mesh on each of its
// humanoid bones, coloured by 4x4 single-colour textures. It must load, its parts must follow
// their bones, and its colours must survive the renderer folding those textures into the colour.
#include <gtest/gtest.h>

#include <filesystem>

#include "runtime/error.h"
#include "runtime/render/renderer.h"
#include "tests/render/render_fixture.h"

using namespace motus;
using namespace motus::render;

namespace {

const std::string kRobot = std::string(MOTUS_SOURCE_DIR) + "/../shared/data/avatars/debug_robot.vrm";

struct Counts {
  int red = 0, green = 0, blue = 0;
};

// Pixels clearly of one primary colour (the robot's three materials), after lighting.
Counts primaries(const std::vector<uint8_t>& px) {
  Counts c;
  for (size_t i = 0; i + 3 < px.size(); i += 4) {
    const int r = px[i], g = px[i + 1], b = px[i + 2];
    if (r > 150 && g < 90 && b < 90) ++c.red;
    if (g > 150 && r < 90 && b < 90) ++c.green;
    if (b > 150 && r < 90 && g < 90) ++c.blue;
  }
  return c;
}

}  // namespace

TEST(RigidAvatar, DebugRobotLoadsWithEveryPartOnANode) {
  if (!std::filesystem::exists(kRobot)) GTEST_SKIP() << "no " << kRobot;
  const Avatar av = load_avatar(kRobot);
  EXPECT_EQ(av.kind, "vrm1");
  ASSERT_GT(av.meshes.size(), 20u);
  for (const AvatarMesh& m : av.meshes) {
    EXPECT_LT(m.skin, 0) << "the robot has no skin";
    EXPECT_GE(m.node, 0) << "a rigid part must hang on a node to move";
  }
  for (const char* bone : {"Hips", "Head", "LeftHand", "RightFoot"})
    EXPECT_GE(av.humanoid[bone_index(bone)], 0) << bone;
}

TEST(RigidAvatar, PartsFollowTheirBonesAndKeepTheirColours) {
  if (!std::filesystem::exists(kRobot)) GTEST_SKIP() << "no " << kRobot;
  const Avatar av = load_avatar(kRobot);
  SceneOptions scene;
  scene.follow = false;
  scene.shot = SceneOptions::Shot::Full;
  Renderer r(rtest::osmesa(), av, 320, 180, scene);
  std::vector<uint8_t> rest, raised;
  r.draw(rest_pose(), 0);
  r.read_rgba(rest);
  const glm::vec3 hand_rest = r.posed().bone_positions[bone_index("LeftHand")];

  // The same left-arm rotation as the default avatar's tests: the hand's part swings with it.
  const Pose arm = rtest::pose_with("LeftUpperArm", {0, 0, 1}, -70, rest_pose());
  r.draw(arm, 0);
  r.read_rgba(raised);
  const glm::vec3 hand_moved = r.posed().bone_positions[bone_index("LeftHand")];
  EXPECT_GT(glm::length(hand_moved - hand_rest), 0.2f) << "the hand bone did not follow the upper arm";

  int changed = 0;
  for (size_t i = 0; i < rest.size(); i += 4)
    if (std::abs(rest[i] - raised[i]) + std::abs(rest[i + 1] - raised[i + 1]) + std::abs(rest[i + 2] - raised[i + 2]) > 60)
      ++changed;
  EXPECT_GT(changed, 200) << "the arm's boxes did not move on screen";

  // Red, green and blue boxes all visible, each as its own colour: a folded texture colour read
  // as the wrong channel or as black would empty one of these.
  const Counts c = primaries(rest);
  EXPECT_GT(c.red, 150);
  EXPECT_GT(c.green, 150);
  EXPECT_GT(c.blue, 150);
}
