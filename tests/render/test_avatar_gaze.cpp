// The eyes on screen: the default avatar's pupils (Look* expressions) go where the look points,
// the shared VRM 0.x avatar's LookLeft / LookRight move its irises, and eye bones (VRM lookAt
// type bone) turn about the head's axes by the avatar's range maps, on a built avatar and on the
// shared debug_robot.
#include <gtest/gtest.h>

#include <filesystem>

#include <glm/gtc/matrix_transform.hpp>

#include "runtime/render/avatar_pose.h"
#include "runtime/render/renderer.h"
#include "tests/render/render_fixture.h"

using namespace motus;
using namespace motus::render;

namespace {

const std::string kShared = std::string(MOTUS_SOURCE_DIR) + "/../shared/data/avatars/";

FaceWeights looking(float yaw, float pitch) {
  FaceWeights f;
  f.valid = true;
  f.gaze_yaw = yaw;
  f.gaze_pitch = pitch;
  return f;
}

std::vector<uint8_t> frame(Renderer& r, const FaceWeights& face) {
  std::vector<uint8_t> px;
  r.draw(rest_pose(), 0, face);
  r.read_rgba(px);
  return px;
}

struct Dark {
  int n = 0;
  double x = 0, y = 0;  // centroid
};
// The darkest pixels (pupils) in a box.
Dark dark_in(const std::vector<uint8_t>& px, int w, int x0, int y0, int x1, int y1) {
  Dark d;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const size_t i = (static_cast<size_t>(y) * w + x) * 4;
      if (px[i] + px[i + 1] + px[i + 2] < 120) ++d.n, d.x += x, d.y += y;
    }
  if (d.n) d.x /= d.n, d.y /= d.n;
  return d;
}

int changed(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  int n = 0;
  for (size_t i = 0; i + 3 < a.size(); i += 4) n += std::abs(a[i] - b[i]) + std::abs(a[i + 1] - b[i + 1]) + std::abs(a[i + 2] - b[i + 2]) > 40;
  return n;
}

glm::vec2 on_screen(const Renderer& r, glm::vec3 p) {
  const glm::vec4 c = r.camera().proj * r.camera().view * glm::vec4(p, 1.0f);
  return {(c.x / c.w * 0.5f + 0.5f) * r.width(), (0.5f - c.y / c.w * 0.5f) * r.height()};
}

// The forward (+Z) of a node's world rotation.
glm::vec3 forward(const PosedAvatar& p, int node) { return glm::normalize(glm::vec3(p.node_world[node] * glm::vec4(0, 0, 1, 0))); }

}  // namespace

TEST(AvatarGaze, DefaultAvatarsPupilsFollowTheLook) {
  const Avatar av = make_default_avatar();
  ASSERT_EQ(av.look_at, Avatar::LookAt::Expression);
  SceneOptions scene;
  scene.follow = false;
  Renderer r(rtest::osmesa(), av, 640, 360, scene);
  r.draw(rest_pose(), 0);
  const glm::vec3 head = r.posed().bone_positions[bone_index("Head")];
  const glm::vec2 eyes = on_screen(r, head + glm::vec3(0, 0.082f, 0.094f));
  const float half = glm::distance(eyes, on_screen(r, head + glm::vec3(0.06f, 0.082f, 0.094f)));
  const int x0 = static_cast<int>(eyes.x - half), x1 = static_cast<int>(eyes.x + half);
  const int y0 = static_cast<int>(eyes.y - 0.5f * half), y1 = static_cast<int>(eyes.y + 0.5f * half);
  const std::vector<uint8_t> ahead = frame(r, looking(0, 0));
  const Dark c = dark_in(ahead, r.width(), x0, y0, x1, y1);
  ASSERT_GT(c.n, 4) << "no pupils where the eyes are";
  // The avatar faces the camera: its left is the screen's right, and image rows run down.
  const Dark left = dark_in(frame(r, looking(25, 0)), r.width(), x0, y0, x1, y1);
  const Dark right = dark_in(frame(r, looking(-25, 0)), r.width(), x0, y0, x1, y1);
  const Dark up = dark_in(frame(r, looking(0, 25)), r.width(), x0, y0, x1, y1);
  const Dark down = dark_in(frame(r, looking(0, -25)), r.width(), x0, y0, x1, y1);
  std::printf("gaze: pupils at x %.1f ahead, %.1f looking left, %.1f right; y %.1f up, %.1f down (eyes %.0f px apart)\n", c.x, left.x,
              right.x, up.y, down.y, half);
  EXPECT_GT(left.x, c.x + 0.5);
  EXPECT_LT(right.x, c.x - 0.5);
  EXPECT_LT(up.y, c.y - 0.3);
  EXPECT_GT(down.y, c.y + 0.3);
  // Only the eyes change.
  const std::vector<uint8_t> l = frame(r, looking(25, 0));
  EXPECT_GT(changed(ahead, l), 4);
  EXPECT_EQ(changed(l, frame(r, looking(25, 0))), 0);
}

TEST(AvatarGaze, EyeBonesTurnAboutTheHead) {
  // The default avatar given two eye nodes under its head, looked at by bone.
  Avatar av = make_default_avatar();
  const int head = av.humanoid[bone_index("Head")];
  for (float sx : {1.0f, -1.0f}) {
    AvatarNode eye;
    eye.name = sx > 0 ? "LeftEye" : "RightEye";
    eye.parent = head;
    eye.translation = {sx * 0.032f, 0.082f, 0.09f};
    av.nodes.push_back(eye);
  }
  av.eye_nodes = {static_cast<int>(av.nodes.size()) - 2, static_cast<int>(av.nodes.size()) - 1};
  av.look_at = Avatar::LookAt::Bone;
  av.look_ranges = LookRanges::bones();  // 90 degrees of look turn the eye 10
  PosedAvatar ahead, left, up, turned;
  pose_avatar(av, rest_pose(), ahead, nullptr);
  const FaceWeights l = looking(45, 0), u = looking(0, 45);
  pose_avatar(av, rest_pose(), left, &l);
  pose_avatar(av, rest_pose(), up, &u);
  for (int e : av.eye_nodes) {
    const glm::vec3 f0 = forward(ahead, e), fl = forward(left, e), fu = forward(up, e);
    EXPECT_NEAR(glm::degrees(std::acos(glm::dot(f0, fl))), 5.0f, 0.1f) << "45 of 90 degrees: 5 of 10";
    EXPECT_GT(fl.x, f0.x) << "a look to the avatar's left (+X) turns the eye there";
    EXPECT_GT(fu.y, f0.y);
    // Where it sits does not move.
    EXPECT_LT(glm::distance(glm::vec3(ahead.node_world[e][3]), glm::vec3(left.node_world[e][3])), 1e-6f);
  }
  // The axes are the head's: with the head turned, a straight look keeps the eye on the head's forward.
  Pose p = rest_pose();
  p.rotations[bone_index("Head")] = glm::angleAxis(glm::radians(30.0f), glm::vec3(0, 1, 0));
  const FaceWeights none = looking(0, 0);
  pose_avatar(av, p, turned, &none);
  const glm::vec3 fh = forward(turned, av.eye_nodes[0]);
  EXPECT_NEAR(glm::degrees(std::atan2(fh.x, fh.z)), 30.0f, 0.1f);
}

TEST(AvatarGaze, SharedAvatarsLookAsTheirFilesSay) {
  const std::string godette = kShared + "Godette_vrm_v4.vrm", robot = kShared + "debug_robot.vrm";
  if (!std::filesystem::exists(godette) || !std::filesystem::exists(robot)) GTEST_SKIP() << "no shared avatars in " << kShared;
  // Godette (VRM 0.x): BlendShape look-at with LookLeft/Right/Up/Down groups; 90 degrees reach 7.1.
  const Avatar g = load_avatar(godette);
  ASSERT_EQ(g.look_at, Avatar::LookAt::Expression);
  for (const AvatarExpression& e : g.look) EXPECT_FALSE(e.binds.empty());
  EXPECT_FLOAT_EQ(g.look_ranges.horizontal_outer.output_scale, 7.1f);
  SceneOptions scene;
  scene.follow = false;
  Renderer r(rtest::osmesa(), g, 640, 360, scene);
  const std::vector<uint8_t> ahead = frame(r, looking(0, 0));
  const int moved = changed(ahead, frame(r, looking(10, 0)));
  std::printf("gaze: Godette looking 10 degrees left changes %d pixels\n", moved);
  EXPECT_GT(moved, 20);
  // debug_robot (VRM 1.0): bone look-at, 90 degrees turn the eye bones 10.
  const Avatar rb = load_avatar(robot);
  ASSERT_EQ(rb.look_at, Avatar::LookAt::Bone);
  ASSERT_GE(rb.eye_nodes[0], 0);
  ASSERT_GE(rb.eye_nodes[1], 0);
  PosedAvatar a, b;
  const FaceWeights l = looking(30, 0);
  pose_avatar(rb, rest_pose(), a, nullptr);
  pose_avatar(rb, rest_pose(), b, &l);
  for (int e : rb.eye_nodes) {
    const glm::mat3 ra(a.node_world[e]), rbm(b.node_world[e]);
    const float turn = glm::degrees(std::acos(std::clamp((glm::dot(ra[0], rbm[0]) + glm::dot(ra[1], rbm[1]) + glm::dot(ra[2], rbm[2]) - 1.0f) / 2.0f, -1.0f, 1.0f)));
    std::printf("gaze: debug_robot's eye node %d turns %.2f degrees for a 30 degree look\n", e, turn);
    EXPECT_NEAR(turn, 30.0f / 9.0f, 0.2f);
  }
}
