#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "runtime/error.h"
#include "runtime/motion/bvh.h"

using namespace motus;

namespace {

const std::string kCmu = std::string(MOTUS_TEST_DATA) + "/motion/cmu_131_01_60f.bvh";

double rot_degrees(const glm::quat& a, const glm::quat& b) {
  glm::dquat d = glm::inverse(glm::dquat(a)) * glm::dquat(b);
  return glm::degrees(2.0 * std::asin(std::min(1.0, glm::length(glm::dvec3(d.x, d.y, d.z)))));
}

std::string error_of(const std::string& text) {
  try {
    parse_bvh(text, "bad.bvh");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const char* kTiny =
    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    " End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n";

}  // namespace

TEST(Bvh, CmuRetargetsWithExactBoneDirections) {
  BvhData b = load_bvh(kCmu);
  BoneMap map = auto_map_bones(b.skeleton, kCmu);
  MotionClip c = to_canonical(b.skeleton, b.motion, map, {}, kCmu);
  EXPECT_EQ(c.frames(), 60);
  EXPECT_DOUBLE_EQ(c.fps, 120.0);
  EXPECT_FALSE(c.parts[static_cast<int>(Part::LeftHand)]);  // CMU has no finger joints
  EXPECT_TRUE(c.parts[static_cast<int>(Part::LeftLeg)]);
  DirectionCheck d = check_directions(b.skeleton, b.motion, map, c, {});
  EXPECT_GT(d.segments, 100);
  EXPECT_LT(d.max_degrees, 5.0) << d.worst_bone;
  // Units: CMU's hips stand about a leg length above the floor once scaled.
  EXPECT_GT(c.root_positions[0].y, 0.7f);
  EXPECT_LT(c.root_positions[0].y, 1.2f);
}

TEST(Bvh, ExportImportRoundTripWithin1e4Degrees) {
  MotionClip c = read_bvh(kCmu);
  auto path = std::filesystem::temp_directory_path() / "motus_test_roundtrip.bvh";
  write_bvh(c, path.string());
  MotionClip d = read_bvh(path.string());
  std::filesystem::remove(path);
  ASSERT_EQ(d.frames(), c.frames());
  double worst = 0, pos = 0;
  for (int t = 0; t < c.frames(); ++t) {
    pos = std::max<double>(pos, glm::length(c.root_positions[t] - d.root_positions[t]));
    for (int j = 0; j < kCanonicalBones; ++j) worst = std::max(worst, rot_degrees(c.rot(t, j), d.rot(t, j)));
  }
  EXPECT_LT(worst, 1e-4);
  EXPECT_LT(pos, 1e-5);
}

TEST(Bvh, BadInputGivesOneLineErrors) {
  std::string good = std::string(kTiny) + "0 90 0 0 0 0\n0 90 0 0 0 1\n";
  EXPECT_NO_THROW(parse_bvh(good, "ok.bvh"));
  std::string unclosed = std::string(kTiny).substr(0, std::string(kTiny).find("}\nMOTION"));
  EXPECT_NE(error_of(unclosed).find("missing closing brace"), std::string::npos) << error_of(unclosed);
  std::string unclosed2 = good;
  unclosed2.erase(unclosed2.find("}\nMOTION"), 2);
  EXPECT_NE(error_of(unclosed2).find("missing \"}\""), std::string::npos) << error_of(unclosed2);
  EXPECT_NE(error_of(std::string(kTiny) + "0 90 0 0 0 0\n").find("data has 1 rows"), std::string::npos);
  EXPECT_NE(error_of(std::string(kTiny) + "0 90 0 0 0 0\n0 90 0 0 0\n").find("has 5 values, expected 6"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kTiny) + "0 nan 0 0 0 0\n0 90 0 0 0 0\n").find("non-finite"), std::string::npos);
  EXPECT_NE(error_of(std::string(kTiny) + "0 1e300 0 0 0 0\n0 90 0 0 0 0\n").find("absurd"), std::string::npos);
  std::string zero = good;
  zero.replace(zero.find("Frames: 2"), 9, "Frames: 0");
  EXPECT_NE(error_of(zero).find("zero frames"), std::string::npos);
  std::string noroot = good;
  noroot.replace(noroot.find("ROOT"), 4, "JOINT");
  EXPECT_NE(error_of(noroot).find("expected ROOT"), std::string::npos);
  std::string badch = good;
  badch.replace(badch.find("CHANNELS 6"), 10, "CHANNELS 7");
  EXPECT_NE(error_of(badch).find("channel count"), std::string::npos);
  std::string few = good;
  few.replace(few.find("CHANNELS 6"), 10, "CHANNELS 5");
  EXPECT_NE(error_of(few).find("unexpected \"Yrotation\""), std::string::npos) << error_of(few);
  for (const auto& msg : {error_of("HIERARCHY\nROOT"), error_of("")}) {
    EXPECT_FALSE(msg.empty());
    EXPECT_EQ(msg.find('\n'), std::string::npos);
  }
}

TEST(Bvh, UnmappableSkeletonListsMissingBones) {
  std::string good = std::string(kTiny) + "0 90 0 0 0 0\n0 90 0 0 0 1\n";
  BvhData b = parse_bvh(good, "tiny.bvh");
  try {
    auto_map_bones(b.skeleton, "tiny.bvh");
    FAIL();
  } catch (const InputError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("LeftUpperArm"), std::string::npos);
    EXPECT_NE(m.find("Head"), std::string::npos);
  }
}
