#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "runtime/error.h"
#include "runtime/motion/fk.h"
#include "runtime/motion/skeleton.h"

using namespace motus;

TEST(Skeleton, EmbeddedJsonMatchesAssetFile) {
  // The library embeds canonical.json at build time; a stale build would disagree with the file.
  std::ifstream in(MOTUS_SOURCE_DIR "/assets/skeleton/canonical.json", std::ios::binary);
  ASSERT_TRUE(in);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), std::string(canonical_skeleton_json()));
}

TEST(Skeleton, CanonicalShape) {
  const Skeleton& s = canonical_skeleton();
  ASSERT_EQ(s.size(), kCanonicalBones);
  EXPECT_EQ(s.bones[0].name, "Hips");
  EXPECT_EQ(s.bones[0].parent, -1);
  for (int i = 1; i < s.size(); ++i) EXPECT_LT(s.bones[i].parent, i) << s.bones[i].name;
  for (const char* n : {"Spine", "Chest", "UpperChest", "Neck", "Head", "LeftHand", "RightToes",
                        "LeftThumbProximal", "RightLittleDistal"})
    EXPECT_GE(bone_index(n), 0) << n;
  EXPECT_EQ(s.bones_of(Part::LeftHand).size(), 15u);
  EXPECT_EQ(s.bones_of(Part::RightHand).size(), 15u);
  EXPECT_EQ(s.bones_of(Part::Face).size(), 0u);
  EXPECT_EQ(s.bones[bone_index("LeftUpperArm")].part, Part::LeftArm);
}

TEST(Skeleton, TPoseFacesPlusZWithLeftAtPlusX) {
  Pose p;
  p.root_position = canonical_skeleton().bones[0].offset;
  p.rotations.assign(kCanonicalBones, glm::quat(1, 0, 0, 0));
  auto g = forward_kinematics(p);
  const auto& lh = g[bone_index("LeftHand")].position;
  const auto& rh = g[bone_index("RightHand")].position;
  EXPECT_GT(lh.x, 0.5f);
  EXPECT_LT(rh.x, -0.5f);
  EXPECT_NEAR(lh.y, rh.y, 1e-6);
  EXPECT_GT(g[bone_index("Head")].position.y, 1.5f);
  EXPECT_GT(g[bone_index("LeftToes")].position.z, g[bone_index("LeftFoot")].position.z);
  EXPECT_LT(g[bone_index("LeftToes")].position.y, 0.1f);
}

TEST(Skeleton, ParseErrorsNameTheProblem) {
  EXPECT_THROW(parse_skeleton_json("{", "x.json"), InputError);
  EXPECT_THROW(parse_skeleton_json(R"({"bones":[{"name":"A","offset":[0,0,0],"part":"root"},
      {"name":"B","parent":"C","offset":[0,0,0],"part":"spine"}]})", "x.json"), InputError);
  try {
    parse_skeleton_json(R"({"bones":[{"name":"A","offset":[0,0],"part":"root"}]})", "x.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("offset"), std::string::npos);
  }
}
