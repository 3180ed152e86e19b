#include <gtest/gtest.h>

#include <random>

#include "runtime/error.h"
#include "runtime/motion/representation.h"

using namespace motus;

namespace {

MotionClip random_clip(int T, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.f, 1.f);
  MotionClip c;
  c.fps = 30;
  c.resize(T);
  glm::vec3 p(0.3f, 0.95f, -1.f);
  for (int t = 0; t < T; ++t) {
    p += glm::vec3(n(rng), 0.1f * n(rng), n(rng)) * 0.02f;
    c.root_positions[t] = p;
    for (int j = 0; j < kCanonicalBones; ++j)
      c.rot(t, j) = glm::normalize(glm::quat(n(rng), n(rng), n(rng), n(rng)));
    // The Hips stay roughly upright (as people do) so the heading is well defined.
    c.rot(t, 0) = glm::angleAxis(0.05f * t + 0.2f * n(rng), glm::vec3(0, 1, 0)) *
                  glm::angleAxis(0.3f * n(rng), glm::normalize(glm::vec3(n(rng), 0.f, n(rng))));
  }
  return c;
}

// Angle between two rotations in degrees (asin form: accurate near zero).
double rot_degrees(const glm::quat& a, const glm::quat& b) {
  glm::dquat d = glm::inverse(glm::dquat(a)) * glm::dquat(b);
  return glm::degrees(2.0 * std::asin(std::min(1.0, glm::length(glm::dvec3(d.x, d.y, d.z)))));
}

}  // namespace

TEST(Representation, LayoutIsContiguousPerPart) {
  const RepLayout& L = rep_layout();
  EXPECT_EQ(L.parts[0].begin, 0);
  for (int p = 1; p < kPartCount; ++p) EXPECT_EQ(L.parts[p].begin, L.parts[p - 1].end);
  EXPECT_EQ(L.parts[kPartCount - 1].end, kRepDim);
  EXPECT_EQ(L.parts[static_cast<int>(Part::LeftHand)].size(), 90);
  EXPECT_EQ(L.parts[static_cast<int>(Part::Face)].size(), 0);
  for (int b = 1; b < kCanonicalBones; ++b) {
    const auto& r = L.parts[static_cast<int>(canonical_skeleton().bones[b].part)];
    EXPECT_GE(L.rot6d[b], r.begin);
    EXPECT_LE(L.rot6d[b] + 6, r.end);
  }
}

TEST(Representation, RoundTripIsLossless) {
  MotionClip c = random_clip(300, 7);
  std::vector<float> rep = encode(c);
  ASSERT_EQ(rep.size(), 300u * kRepDim);
  MotionClip d = decode(rep, c.frames(), c.fps, root_start(c));
  float max_pos = 0;
  double max_rot = 0;
  for (int t = 0; t < c.frames(); ++t) {
    max_pos = std::max(max_pos, glm::length(c.root_positions[t] - d.root_positions[t]));
    for (int j = 0; j < kCanonicalBones; ++j) max_rot = std::max(max_rot, rot_degrees(c.rot(t, j), d.rot(t, j)));
  }
  EXPECT_LE(max_pos, 1e-5f);
  EXPECT_LE(max_rot, 1e-3);  // degrees; float32 quaternions
  // And the re-encoded decode matches the encoding column by column.
  std::vector<float> rep2 = encode(d);
  float max_col = 0;
  for (size_t i = 0; i < rep.size(); ++i) max_col = std::max(max_col, std::abs(rep[i] - rep2[i]));
  // Velocity columns are position differences times 30 fps, so float rounding of ~1e-7 m shows
  // up at ~1e-5 here, a little more or less with the compiler's contraction (clang: 1.4e-5).
  EXPECT_LE(max_col, 3e-5f);
}

TEST(Representation, VelocitiesAreInTheHeadingFrame) {
  // Walk forward along the character's facing at 1 m/s while facing +X: heading-frame
  // velocity is (0, 1) and the yaw rate zero.
  MotionClip c;
  c.fps = 30;
  c.resize(10);
  glm::quat face_x = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));
  for (int t = 0; t < 10; ++t) {
    c.root_positions[t] = glm::vec3(t / 30.0f, 0.9f, 0.0f);
    c.rot(t, 0) = face_x;
  }
  auto rep = encode(c);
  for (int t = 0; t < 10; ++t) {
    EXPECT_NEAR(rep[t * kRepDim + 0], 0.0f, 1e-5);
    EXPECT_NEAR(rep[t * kRepDim + 1], 0.0f, 1e-4);
    EXPECT_NEAR(rep[t * kRepDim + 2], 1.0f, 1e-4);
    EXPECT_NEAR(rep[t * kRepDim + 3], 0.9f, 1e-6);
  }
}

TEST(Representation, DecodeRejectsWrongSizes) {
  std::vector<float> rep(kRepDim * 2 + 1);
  EXPECT_THROW(decode(rep, 2, 30.0), InputError);
  std::vector<float> ok(kRepDim * 2);
  EXPECT_THROW(decode(ok, 2, 0.0), InputError);
}

TEST(Representation, StatsRoundTrip) {
  RepStats s;
  s.mean.assign(kRepDim, 0.5f);
  s.std.assign(kRepDim, 2.0f);
  std::vector<float> v(kRepDim * 3);
  for (size_t i = 0; i < v.size(); ++i) v[i] = static_cast<float>(i) * 0.01f;
  auto w = v;
  s.normalize(w);
  EXPECT_NEAR(w[10], (v[10] - 0.5f) / 2.0f, 1e-6);
  s.denormalize(w);
  for (size_t i = 0; i < v.size(); ++i) EXPECT_NEAR(w[i], v[i], 1e-5);
}
