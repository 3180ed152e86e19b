// Skinning: bending the elbow moves forearm vertices and leaves the upper arm's where they were,
// on the CPU formula and on the GPU (transform feedback of the real vertex shader) alike.
#include <gtest/gtest.h>

#include "runtime/render/renderer.h"
#include "tests/render/render_fixture.h"

using namespace motus;
using namespace motus::render;

namespace {

// Vertices bound entirely (weight 1) to `bone` in the default avatar's single skin.
std::vector<size_t> rigid_to(const Avatar& av, const char* bone) {
  std::vector<size_t> out;
  const int b = bone_index(bone);
  const AvatarMesh& m = av.meshes[0];
  for (size_t i = 0; i < m.vertices.size(); ++i)
    if (m.vertices[i].joints[0] == b && m.vertices[i].weights[0] > 0.999f) out.push_back(i);
  return out;
}

}  // namespace

TEST(RenderSkinning, ElbowBendMovesForearmOnly) {
  const Avatar av = make_default_avatar();
  const auto upper = rigid_to(av, "LeftUpperArm");
  const auto fore = rigid_to(av, "LeftLowerArm");
  ASSERT_GT(upper.size(), 50u);
  ASSERT_GT(fore.size(), 50u);
  PosedAvatar rest, bent;
  pose_avatar(av, rest_pose(), rest);
  pose_avatar(av, rtest::pose_with("LeftLowerArm", {0, 1, 0}, 90, rest_pose()), bent);
  const auto a = skin_vertices(av, 0, rest), b = skin_vertices(av, 0, bent);
  for (size_t i : upper) EXPECT_LT(glm::distance(a[i], b[i]), 1e-5f) << "upper-arm vertex " << i << " moved";
  double moved = 0;
  for (size_t i : fore) moved += glm::distance(a[i], b[i]) / fore.size();
  EXPECT_GT(moved, 0.08) << "forearm vertices barely moved";
  // The rest pose reproduces the bind positions.
  for (size_t i = 0; i < a.size(); i += 97) EXPECT_LT(glm::distance(a[i], av.meshes[0].vertices[i].position), 1e-5f);
}

TEST(RenderSkinning, GpuMatchesCpu) {
  const Avatar av = make_default_avatar();
  Renderer r(rtest::osmesa(), av, 64, 64);
  Pose p = rtest::pose_with("LeftLowerArm", {0, 1, 0}, 90, rest_pose());
  p = rtest::pose_with("RightUpperArm", {0, 0, 1}, 60, p);
  p.root_position += glm::vec3(0.1f, 0.0f, -0.2f);
  const auto gpu = r.gpu_skinned_positions(p, 0);
  PosedAvatar posed;
  pose_avatar(av, p, posed);
  const auto cpu = skin_vertices(av, 0, posed);
  ASSERT_EQ(gpu.size(), cpu.size());
  float worst = 0;
  for (size_t i = 0; i < cpu.size(); ++i) worst = std::max(worst, glm::distance(gpu[i], cpu[i]));
  EXPECT_LT(worst, 1e-4f);
  const auto upper = rigid_to(av, "LeftUpperArm");
  PosedAvatar rest;
  pose_avatar(av, rest_pose(), rest);
  const auto rest_pos = skin_vertices(av, 0, rest);
  // The root moved by (0.1, 0, -0.2), so the upper arm moved exactly that much and no more.
  for (size_t i : upper) EXPECT_NEAR(glm::distance(gpu[i], rest_pos[i]), std::sqrt(0.05f), 1e-4f);
}
