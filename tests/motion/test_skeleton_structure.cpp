// Capture skeletons found by their shape: a GENEA 2023 style rig (Talking With Hands names: b_root,
// b_spine0..3, twist joints), the same rig with numbered joints, and the real CMU and Bandai rigs
// with every name scrambled. Each must map onto the joints a person would pick, convert with the
// bone directions kept, and re-import from the BVH motus writes.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <map>
#include <fstream>
#include <sstream>

#include "runtime/error.h"
#include "runtime/motion/bvh.h"
#include "runtime/motion/skeleton_structure.h"

using namespace motus;
namespace fs = std::filesystem;

namespace {

struct J {
  std::string name;
  glm::dvec3 offset;
  std::vector<J> children;
  bool end = false;  // an End Site after it, at `tip`
  glm::dvec3 tip{0};
};

J leaf(std::string n, glm::dvec3 o, glm::dvec3 tip) { return {std::move(n), o, {}, true, tip}; }
J joint(std::string n, glm::dvec3 o, std::vector<J> ch) { return {std::move(n), o, std::move(ch), false, {}}; }

// A T-pose, facing +Z, in centimetres, with the GENEA 2023 joint names (`prefix` "b_").
J genea_rig() {
  auto arm = [](const std::string& s, double x) {
    auto finger = [&](const std::string& f, glm::dvec3 base, int first, int joints) {
      std::function<J(int)> build = [&](int k) -> J {
        const std::string n = "b_" + s + "_" + f + std::to_string(first + k);
        const glm::dvec3 o = k == 0 ? base : glm::dvec3(x * 2.6, 0, 0);
        return k + 1 == joints ? leaf(n, o, {x * 2.0, 0, 0}) : joint(n, o, {build(k + 1)});
      };
      return build(0);
    };
    return joint("b_" + s + "_shoulder", {x * 4, 6, 0},
                 {joint("b_" + s + "_arm", {x * 13, 0, 0},
                        {joint("b_" + s + "_arm_twist", {x * 14, 0, 0},
                               {joint("b_" + s + "_forearm", {x * 14, 0, 0},
                                      {joint("b_" + s + "_wrist_twist", {x * 13, 0, 0},
                                             {joint("b_" + s + "_wrist", {x * 13, 0, 0},
                                                    {finger("thumb", {x * 2, -1.5, 3}, 0, 4),
                                                     finger("index", {x * 9, 0, 2.2}, 1, 3),
                                                     finger("middle", {x * 9.3, 0, 0.4}, 1, 3),
                                                     finger("ring", {x * 8.8, 0, -1.3}, 1, 3),
                                                     finger("pinky", {x * 8.2, -0.3, -2.8}, 1, 3)})})})})})});
  };
  auto leg = [](const std::string& s, double x) {
    return joint("b_" + s + "_upleg", {x * 9, -6, 0},
                 {joint("b_" + s + "_leg", {0, -42, 0},
                        {joint("b_" + s + "_foot_twist", {0, -20, 0},
                               {joint("b_" + s + "_foot", {0, -20, 0}, {leaf("b_" + s + "_toe", {0, -6, 13}, {0, 0, 5})})})})});
  };
  return joint("b_root", {0, 95, 0},
               {joint("b_spine0", {0, 8, 0},
                      {joint("b_spine1", {0, 10, 0},
                             {joint("b_spine2", {0, 10, 0},
                                    {joint("b_spine3", {0, 10, 0},
                                           {joint("b_neck0", {0, 12, 1}, {joint("b_head", {0, 10, 0}, {leaf("b_head_null", {0, 14, 1}, {0, 6, 0})})}),
                                            arm("l", 1), arm("r", -1)})})})}),
                leg("l", 1), leg("r", -1)});
}

// BVH text for a rig: every joint has 3 rotation channels (the root 6); `frames` rows where frame
// f bends the joint `bend` by f * 30 degrees about Y.
std::string bvh_of(const J& root, int frames, const std::string& bend, std::function<std::string(const std::string&)> rename = nullptr) {
  std::ostringstream h, row_tpl;
  std::vector<std::string> order;
  std::function<void(const J&, int)> emit = [&](const J& j, int depth) {
    const std::string pad(depth, ' ');
    const std::string name = rename ? rename(j.name) : j.name;
    h << pad << (depth == 0 ? "ROOT " : "JOINT ") << name << "\n" << pad << "{\n";
    h << pad << " OFFSET " << j.offset.x << " " << j.offset.y << " " << j.offset.z << "\n";
    h << pad << (depth == 0 ? " CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                            : " CHANNELS 3 Zrotation Xrotation Yrotation\n");
    order.push_back(j.name);
    for (const J& c : j.children) emit(c, depth + 1);
    if (j.end)
      h << pad << " End Site\n" << pad << " {\n" << pad << "  OFFSET " << j.tip.x << " " << j.tip.y << " " << j.tip.z << "\n" << pad << " }\n";
    h << pad << "}\n";
  };
  emit(root, 0);
  std::ostringstream out;
  out << "HIERARCHY\n" << h.str() << "MOTION\nFrames: " << frames << "\nFrame Time: 0.0333333\n";
  for (int f = 0; f < frames; ++f) {
    out << "0 " << root.offset.y << " 0";
    for (size_t i = 0; i < order.size(); ++i) out << " 0 0 " << (order[i] == bend ? f * 30.0 : 0.0);
    out << "\n";
  }
  return out.str();
}

std::map<std::string, std::string> mapped_names(const BvhData& b, const BoneMap& map) {
  std::map<std::string, std::string> out;
  for (int c = 0; c < kCanonicalBones; ++c)
    if (map[c] >= 0) out[canonical_skeleton().bones[c].name] = b.skeleton.names[map[c]];
  return out;
}

const std::map<std::string, std::string> kGeneaWant = {
    {"Hips", "b_root"}, {"Spine", "b_spine0"}, {"Chest", "b_spine2"}, {"UpperChest", "b_spine3"},
    {"Neck", "b_neck0"}, {"Head", "b_head"}, {"LeftShoulder", "b_l_shoulder"}, {"LeftUpperArm", "b_l_arm"},
    {"LeftLowerArm", "b_l_forearm"}, {"LeftHand", "b_l_wrist"}, {"RightUpperArm", "b_r_arm"},
    {"RightLowerArm", "b_r_forearm"}, {"RightHand", "b_r_wrist"}, {"LeftUpperLeg", "b_l_upleg"},
    {"LeftLowerLeg", "b_l_leg"}, {"LeftFoot", "b_l_foot"}, {"LeftToes", "b_l_toe"}, {"RightFoot", "b_r_foot"},
    {"LeftThumbProximal", "b_l_thumb0"}, {"LeftIndexProximal", "b_l_index1"}, {"LeftLittleDistal", "b_l_pinky3"},
    {"RightMiddleIntermediate", "b_r_middle2"}, {"RightRingProximal", "b_r_ring1"}};

std::string numbered(const std::string& n) {
  static std::map<std::string, std::string> ids;
  auto [it, fresh] = ids.emplace(n, "joint" + std::to_string(ids.size()));
  return it->second;
}

std::string write_tmp(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / ("motus_structure_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string p = (dir / name).string();
  std::ofstream(p) << text;
  return p;
}

}  // namespace

TEST(SkeletonStructure, GeneaNamesConvert) {
  const BvhData b = parse_bvh(bvh_of(genea_rig(), 2, "b_l_forearm"), "genea.bvh");
  const auto got = mapped_names(b, auto_map_bones(b.skeleton, "genea.bvh"));
  for (const auto& [bone, joint] : kGeneaWant) EXPECT_EQ(got.count(bone) ? got.at(bone) : "-", joint) << bone;
}

TEST(SkeletonStructure, NumberedJointsMapByShapeAlone) {
  const BvhData b = parse_bvh(bvh_of(genea_rig(), 2, "b_l_forearm", numbered), "numbered.bvh");
  const BoneMap shape = map_bones_by_structure(b.skeleton);
  const auto got = mapped_names(b, shape);
  for (const auto& [bone, joint] : kGeneaWant) EXPECT_EQ(got.count(bone) ? got.at(bone) : "-", numbered(joint)) << bone;
  EXPECT_EQ(auto_map_bones(b.skeleton, "numbered.bvh"), shape) << "no name matches: the shape decides everything";
}

// Converted by shape, the motion is the named rig's motion: the bent forearm bends on the left
// and the directions survive; the BVH motus writes reads back to the same clip.
TEST(SkeletonStructure, NumberedRigConvertsAndReimports) {
  const std::string named = bvh_of(genea_rig(), 4, "b_l_forearm");
  const std::string anon = bvh_of(genea_rig(), 4, "b_l_forearm", numbered);
  const MotionClip a = bvh_to_canonical(parse_bvh(named, "named.bvh"), "named.bvh");
  const BvhData nb = parse_bvh(anon, "numbered.bvh");
  const MotionClip c = bvh_to_canonical(nb, "numbered.bvh");
  ASSERT_EQ(c.frames(), 4);
  const int lower = bone_index("LeftLowerArm");
  for (int f = 0; f < 4; ++f)
    for (int bone = 0; bone < kCanonicalBones; ++bone)
      EXPECT_GT(std::abs(glm::dot(a.rot(f, bone), c.rot(f, bone))), 1.0f - 1e-5f)
          << "frame " << f << " " << canonical_skeleton().bones[bone].name;
  EXPECT_LT(std::abs(glm::dot(c.rot(3, lower), glm::quat(1, 0, 0, 0))), 0.8f) << "the left forearm bends";
  EXPECT_GT(std::abs(glm::dot(c.rot(3, bone_index("RightLowerArm")), glm::quat(1, 0, 0, 0))), 0.9999f);
  const DirectionCheck d = check_directions(nb.skeleton, nb.motion, auto_map_bones(nb.skeleton, "numbered.bvh"), c, {});
  EXPECT_LT(d.max_degrees, 1.0) << d.worst_bone;
  const std::string out = write_tmp("numbered_out.bvh", bvh_text(c));
  const MotionClip back = read_bvh(out);
  ASSERT_EQ(back.frames(), c.frames());
  for (int f = 0; f < 4; ++f)
    EXPECT_GT(std::abs(glm::dot(back.rot(f, lower), c.rot(f, lower))), 1.0f - 1e-5f);
}

// Real rigs with their names scrambled: the shape finds the joints their names give.
TEST(SkeletonStructure, RealRigsWithScrambledNames) {
  for (const char* file : {"cmu_131_01_60f.bvh", "bandai_wave-both-hands_active_001_60f.bvh"}) {
    SCOPED_TRACE(file);
    const std::string path = std::string(MOTUS_TEST_DATA) + "/motion/" + file;
    BvhData b = load_bvh(path);
    const BoneMap by_name = auto_map_bones(b.skeleton, path);
    for (size_t j = 0; j < b.skeleton.names.size(); ++j) b.skeleton.names[j] = "n" + std::to_string(j);
    const BoneMap shape = map_bones_by_structure(b.skeleton, &b.motion);
    for (const char* bone : {"Hips", "Head", "LeftUpperArm", "LeftLowerArm", "LeftHand", "RightUpperArm", "RightLowerArm",
                             "RightHand", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "RightUpperLeg", "RightLowerLeg", "RightFoot"})
      EXPECT_EQ(shape[bone_index(bone)], by_name[bone_index(bone)]) << bone;
    const BoneMap map = auto_map_bones(b.skeleton, path, 1, 1, &b.motion);
    const MotionClip c = to_canonical(b.skeleton, b.motion, map, {}, path);
    const DirectionCheck d = check_directions(b.skeleton, b.motion, map, c, {});
    EXPECT_LT(d.max_degrees, 5.0) << d.worst_bone;
  }
}

TEST(SkeletonStructure, NotAHumanoidStillListsWhatIsMissing) {
  // A chain with a fork: no two feet, no hands.
  const J snake = joint("a", {0, 10, 0}, {joint("b", {0, 10, 0}, {leaf("c", {0, 10, 0}, {0, 5, 0}), leaf("d", {5, 0, 0}, {5, 0, 0})})});
  const BvhData b = parse_bvh(bvh_of(snake, 1, ""), "snake.bvh");
  try {
    auto_map_bones(b.skeleton, "snake.bvh");
    FAIL() << "a snake is not a humanoid";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("snake.bvh"), std::string::npos) << m;
    EXPECT_NE(m.find("Hips"), std::string::npos) << m;
    EXPECT_NE(m.find("by the shape"), std::string::npos) << m;
  }
}
