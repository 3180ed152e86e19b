// Window plans, seam weights, pose blending and latency percentiles: exact arithmetic.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "runtime/error.h"
#include "runtime/motion/skeleton.h"
#include "runtime/stream/blend.h"
#include "runtime/stream/latency_stats.h"
#include "runtime/stream/live_idle.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/window_plan.h"

using namespace motus;

TEST(BlendPlan, OfflineWindowsCoverEveryFrame) {
  OfflinePlan p;  // 300 / 270 / 30
  EXPECT_EQ(p.windows_for(1), 1);
  EXPECT_EQ(p.windows_for(300), 1);
  EXPECT_EQ(p.windows_for(301), 2);
  EXPECT_EQ(p.windows_for(570), 2);
  EXPECT_EQ(p.windows_for(571), 3);
  for (int64_t total : {1, 30, 299, 300, 301, 569, 570, 571, 108000}) {
    const int64_t n = p.windows_for(total);
    EXPECT_GE(p.end(n - 1), total) << total;
    if (n > 1) {
      EXPECT_LT(p.end(n - 2), total) << total;  // no window more than needed
    }
  }
}

TEST(BlendPlan, OfflineWeightsRiseLinearlyAcrossTheOverlap) {
  OfflinePlan p;
  EXPECT_EQ(p.weight(0, 5), 1.0);
  const int64_t s = p.start(1);
  double prev = 0;
  for (int i = 0; i < p.blend; ++i) {
    const double w = p.weight(1, s + i);
    EXPECT_GT(w, prev);
    EXPECT_LT(w, 1.0);
    EXPECT_NEAR(w - prev, 1.0 / (p.blend + 1), 1e-12);
    prev = w;
  }
  EXPECT_EQ(p.weight(1, s + p.blend), 1.0);
}

TEST(BlendPlan, LivePlanCommitsEveryFrameOnce) {
  LivePlan p{24, 12, 4, 4};
  p.validate();
  EXPECT_EQ(p.hop(), 8);
  for (int64_t k = 0; k < 5; ++k) {
    EXPECT_EQ(p.commit_end(k), p.commit_begin(k + 1));
    EXPECT_EQ(p.first(k) + p.context, p.commit_begin(k));             // context is all committed earlier
    EXPECT_EQ(p.needed_end(k), p.commit_end(k) + p.lookahead);        // lookahead heard, not committed
  }
  EXPECT_THROW((LivePlan{10, 6, 4, 2}).validate(), ArgumentError);  // no new frames
  EXPECT_THROW((LivePlan{24, 12, 2, 4}).validate(), ArgumentError);  // blend longer than lookahead
  EXPECT_THROW((OfflinePlan{300, 310, 30}).validate(), ArgumentError);
}

TEST(BlendPlan, PoseBlendEndpointsAndShortestArc) {
  Pose a = IdleMotion::relaxed_pose();
  Pose b = a;
  for (auto& q : b.rotations) q = -q;  // the same rotations on the other hemisphere
  b.root_position += glm::vec3(1, 0, 0);
  const Pose m = blend_poses(a, b, 0.5);
  for (size_t i = 0; i < a.rotations.size(); ++i)
    EXPECT_NEAR(std::abs(glm::dot(m.rotations[i], a.rotations[i])), 1.0f, 1e-5f) << i;  // no flip through 0
  EXPECT_NEAR(m.root_position.x, a.root_position.x + 0.5f, 1e-6f);
  const Pose e0 = blend_poses(a, b, 0.0), e1 = blend_poses(a, b, 1.0);
  EXPECT_NEAR(e0.root_position.x, a.root_position.x, 1e-6f);
  EXPECT_NEAR(e1.root_position.x, b.root_position.x, 1e-6f);
}

TEST(BlendPlan, IdleBreathesAndHoldEasesWithoutJumps) {
  IdleMotion idle;
  const Pose p0 = idle.at(0), p1 = idle.at(45);
  const int chest = bone_index("Chest");
  EXPECT_LT(std::abs(glm::dot(p0.rotations[chest], p1.rotations[chest])), 1.0f - 1e-7f);  // not frozen
  // A hold from a far-away pose reaches idle, one small step at a time.
  Pose from = idle.base();
  for (auto& q : from.rotations) q = glm::normalize(q * glm::angleAxis(0.8f, glm::vec3(0, 0, 1)));
  Pose prev = from;
  double max_step = 0;
  for (int i = 0; i <= 90; ++i) {
    Pose h = hold_toward_idle(from, idle, i, i);
    for (size_t j = 0; j < h.rotations.size(); ++j)
      max_step = std::max<double>(max_step, 2 * std::acos(std::min(1.0f, std::abs(glm::dot(h.rotations[j], prev.rotations[j])))));
    prev = h;
  }
  EXPECT_EQ(hold_toward_idle(from, idle, 0, 0).rotations[3], from.rotations[3]);
  const Pose end = hold_toward_idle(from, idle, 90, 90), target = idle.at(90);
  EXPECT_NEAR(std::abs(glm::dot(end.rotations[chest], target.rotations[chest])), 1.0f, 1e-5f);
  EXPECT_LT(max_step, 0.8 / 10);  // 0.8 rad spread over >= 10 frames, never a jump
}

TEST(BlendPlan, SilenceGateWaitsThenFades) {
  SilenceGate g(1.0, 0.5, -11.5f);
  for (int i = 0; i < 30; ++i) EXPECT_EQ(g.next(-20.0f), 0.0) << i;  // a pause shorter than 1 s
  double w = 0;
  for (int i = 0; i < 15; ++i) w = g.next(-20.0f);
  EXPECT_NEAR(w, 1.0, 1e-9);
  EXPECT_LT(g.next(-2.0f), 1.0);  // speech resumes: fades back
}

TEST(BlendPlan, LatencyPercentilesMatchSortedSamples) {
  LatencyStats s;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> d(0.05, 0.6);
  std::vector<double> v;
  for (int i = 0; i < 5000; ++i) {
    v.push_back(d(rng));
    s.add(v.back());
  }
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) { return v[static_cast<size_t>(std::ceil(q * v.size())) - 1] * 1000; };
  EXPECT_NEAR(s.percentile_ms(0.5), rank(0.5), 0.26);
  EXPECT_NEAR(s.percentile_ms(0.95), rank(0.95), 0.26);
  EXPECT_DOUBLE_EQ(s.max_ms(), v.back() * 1000);
}
