// Masked completion with the shipped model: kept entries bit for bit, seams as smooth as the
// clip (a hard cut is not), the root rejoining after a generated gap, prediction, window chains.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "runtime/complete/completion.h"
#include "runtime/complete/completion_request.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/motion/fk.h"
#include "runtime/motion/skeleton.h"
#include "runtime/thread_pool.h"

using namespace motus;

namespace {

const std::string kShipped = std::string(MOTUS_SOURCE_DIR) + "/assets/models/default.safetensors";

// A clip with slow, smooth motion on every bone and a walking root (30 fps).
MotionClip wave_clip(int frames) {
  MotionClip c;
  c.fps = 30;
  c.resize(frames);
  for (int f = 0; f < frames; ++f) {
    const float t = f / 30.0f;
    c.root_positions[f] = glm::vec3(0.2f * std::sin(0.5f * t), 0.95f + 0.01f * std::sin(2.0f * t), 0.3f * t);
    for (int b = 0; b < kCanonicalBones; ++b) {
      const float a = 0.25f * std::sin(1.3f * t + 0.37f * b);
      c.rot(f, b) = glm::angleAxis(a, glm::normalize(glm::vec3(std::sin(b * 1.1f), 1.0f, std::cos(b * 0.7f))));
    }
  }
  return c;
}

std::vector<glm::vec3> world_positions(const Pose& pose) {
  std::vector<glm::vec3> p;
  for (const GlobalTransform& g : forward_kinematics(pose)) p.push_back(g.position);
  return p;
}

// Mean joint displacement between consecutive frames (m), frame f against f - 1.
std::vector<double> steps(const MotionClip& c) {
  std::vector<double> s(c.frames(), 0.0);
  std::vector<glm::vec3> prev = world_positions(c.pose(0));
  for (int f = 1; f < c.frames(); ++f) {
    const std::vector<glm::vec3> p = world_positions(c.pose(f));
    double d = 0;
    for (size_t j = 0; j < p.size(); ++j) d += glm::length(p[j] - prev[j]);
    s[f] = d / p.size();
    prev = p;
  }
  return s;
}

double max_step(const std::vector<double>& s, int from, int to) {
  return *std::max_element(s.begin() + from, s.begin() + to);
}

class Completion : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = std::shared_ptr<const Model>(Model::load(kShipped));
    pool_ = std::make_unique<ThreadPool>(2);
  }
  static void TearDownTestSuite() {
    pool_.reset();
    model_.reset();
  }
  static CompletionOptions options() {
    CompletionOptions o;
    o.sampler.steps = 4;
    o.sampler.guidance = 1.0f;
    o.window = 120;
    o.context = 30;
    o.smooth_hz = model_->config().smooth_hz;
    return o;
  }
  static MotionClip run(const MotionClip& clip, const CompletionRequest& r, CompletionStats* st = nullptr) {
    const CompletionMask m = build_mask(r, clip, "test");
    return complete_motion(*model_, *pool_, clip, m.keep, nullptr, options(), st);
  }
  static std::shared_ptr<const Model> model_;
  static std::unique_ptr<ThreadPool> pool_;
};
std::shared_ptr<const Model> Completion::model_;
std::unique_ptr<ThreadPool> Completion::pool_;

Span span(const std::string& s) { return parse_span(s, "--fill"); }

bool same_quat(const glm::quat& a, const glm::quat& b) { return a.w == b.w && a.x == b.x && a.y == b.y && a.z == b.z; }

}  // namespace

TEST_F(Completion, FillKeepsEveryOtherFrameBitForBitAndJoinsSmoothly) {
  const MotionClip in = wave_clip(150);
  CompletionRequest r;
  r.fills = {span("60f-90f")};
  CompletionStats st;
  const MotionClip out = run(in, r, &st);
  ASSERT_EQ(out.frames(), in.frames());
  EXPECT_EQ(st.generated, 30);
  for (int f = 0; f < in.frames(); ++f) {
    if (f >= 60 && f < 90) continue;
    EXPECT_EQ(out.root_positions[f], in.root_positions[f]) << f;
    for (int b = 0; b < kCanonicalBones; ++b) ASSERT_TRUE(same_quat(out.rot(f, b), in.rot(f, b))) << f << " " << b;
  }
  // The span is new motion, not a copy.
  int moved = 0;
  for (int f = 60; f < 90; ++f) moved += std::abs(glm::dot(out.rot(f, 7), in.rot(f, 7))) < 0.999f;
  EXPECT_GT(moved, 10);
  // Seams: the step into and out of the span is within the clip's own largest step (x1.5); a
  // hard cut to other frames of the same clip is not.
  const std::vector<double> si = steps(in), so = steps(out);
  const double clip_max = max_step(si, 1, in.frames());
  EXPECT_LE(so[60], 1.5 * clip_max);
  EXPECT_LE(so[90], 1.5 * clip_max);
  MotionClip cut = in;
  for (int f = 60; f < 90; ++f) cut.set_pose(f, in.pose(f + 40));
  const std::vector<double> sc = steps(cut);
  EXPECT_GT(std::max(sc[60], sc[90]), 1.5 * clip_max) << "the hard-cut control must fail the bound";
}

TEST_F(Completion, GeneratedRootRejoinsTheKeptRootAfterTheGap) {
  const MotionClip in = wave_clip(150);
  CompletionRequest r;
  r.fills = {span("40f-100f")};
  const MotionClip out = run(in, r);
  const std::vector<double> si = steps(in), so = steps(out);
  double root_clip = 0;
  for (int f = 1; f < in.frames(); ++f)
    root_clip = std::max(root_clip, static_cast<double>(glm::length(in.root_positions[f] - in.root_positions[f - 1])));
  EXPECT_LE(glm::length(out.root_positions[100] - out.root_positions[99]), 2.0 * root_clip);
  EXPECT_LE(glm::length(out.root_positions[40] - out.root_positions[39]), 2.0 * root_clip);
  EXPECT_LE(so[100], 1.5 * max_step(si, 1, in.frames()));
}

TEST_F(Completion, PartsRegenerateOnlyThoseBones) {
  const MotionClip in = wave_clip(90);
  CompletionRequest r;
  r.parts = parse_parts("left_arm,right_hand", "--parts");
  const MotionClip out = run(in, r);
  const Skeleton& sk = canonical_skeleton();
  int changed = 0;
  for (int b = 0; b < kCanonicalBones; ++b) {
    const Part p = sk.bones[b].part;
    const bool regen = p == Part::LeftArm || p == Part::RightHand;
    for (int f = 0; f < in.frames(); ++f) {
      if (!regen) {
        ASSERT_TRUE(same_quat(out.rot(f, b), in.rot(f, b))) << sk.bones[b].name << " frame " << f;
      } else if (std::abs(glm::dot(out.rot(f, b), in.rot(f, b))) < 0.9999f) {
        ++changed;
      }
    }
  }
  for (int f = 0; f < in.frames(); ++f) EXPECT_EQ(out.root_positions[f], in.root_positions[f]);
  EXPECT_GT(changed, in.frames());  // the named parts really were regenerated
}

TEST_F(Completion, ExtendContinuesPastTheEndFromTheLastFrame) {
  const MotionClip in = wave_clip(80);
  CompletionRequest r;
  r.extend_seconds = 1.0;
  const MotionClip out = run(in, r);
  ASSERT_EQ(out.frames(), 110);
  for (int f = 0; f < 80; ++f) ASSERT_TRUE(same_quat(out.rot(f, 9), in.rot(f, 9)));
  const std::vector<double> si = steps(in), so = steps(out);
  EXPECT_LE(so[80], 1.5 * max_step(si, 1, in.frames()));
}

TEST_F(Completion, LongRequestsChainWindowsWithoutASeam) {
  // 300 frames of part completion with 120-frame windows: three windows, each continuing the last.
  const MotionClip in = wave_clip(300);
  CompletionRequest r;
  r.parts = parse_parts("right_arm", "--parts");
  CompletionStats st;
  const MotionClip out = run(in, r, &st);
  EXPECT_EQ(st.windows, 3);  // [0, 120), [90, 210), [180, 300): 30 frames of context each
  const std::vector<double> so = steps(out), si = steps(in);
  // Window boundaries at 120, 210, 300: no step there beyond the clip's largest (x1.5).
  for (int f : {120, 210}) EXPECT_LE(so[f], 1.5 * max_step(si, 1, in.frames())) << f;
}

TEST_F(Completion, RefusesRequestsThatGenerateNothingOrMismatch) {
  const MotionClip in = wave_clip(40);
  std::vector<PartMask> keep(40, kAllParts);
  EXPECT_THROW(complete_motion(*model_, *pool_, in, keep, nullptr, options()), InputError);
  keep.resize(20);
  EXPECT_THROW(complete_motion(*model_, *pool_, in, keep, nullptr, options()), InputError);
  MotionClip at60 = in;
  at60.fps = 60;
  EXPECT_THROW(complete_motion(*model_, *pool_, at60, std::vector<PartMask>(40, PartMask{}), nullptr, options()), InputError);
}

TEST(CompletionRequest, SpansParseSecondsAndFrames) {
  Span s = parse_span("2.5-4", "--fill");
  EXPECT_DOUBLE_EQ(s.from.value, 2.5);
  EXPECT_FALSE(s.from.frames);
  s = parse_span("75f-120f", "--fill");
  EXPECT_TRUE(s.from.frames && s.to.frames);
  EXPECT_EQ(s.to.value, 120);
  for (const char* bad : {"", "3", "a-b", "1-", "-2", "1.5f-3f", "1-2-3", "1e999-2", "nan-2"})
    EXPECT_THROW(parse_span(bad, "--fill"), ArgumentError) << bad;
}

TEST(CompletionRequest, PartNamesAreChecked) {
  const PartMask m = parse_parts("left_hand,right_hand", "--parts");
  EXPECT_TRUE(m[static_cast<int>(Part::LeftHand)] && m[static_cast<int>(Part::RightHand)]);
  EXPECT_FALSE(m[static_cast<int>(Part::Spine)]);
  try {
    parse_parts("left_hnd", "--parts");
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("no body part 'left_hnd'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_parts("face", "--parts"), ArgumentError);  // no channels to regenerate
  EXPECT_THROW(parse_parts(",", "--parts"), ArgumentError);
}

TEST(CompletionRequest, MasksFollowTheRulesAndRefuseBadSpans) {
  const MotionClip in = wave_clip(90);  // 3 s
  CompletionRequest r;
  r.fills = {parse_span("1-2", "--fill")};
  r.parts = parse_parts("spine", "--parts");
  r.extend_seconds = 0.5;
  const CompletionMask m = build_mask(r, in, "clip.bvh");
  ASSERT_EQ(m.keep.size(), 105u);
  const int spine = static_cast<int>(Part::Spine), head = static_cast<int>(Part::Head);
  EXPECT_TRUE(m.keep[29][spine]);
  EXPECT_FALSE(m.keep[30][spine]);
  EXPECT_TRUE(m.keep[30][head]);  // only the named part inside the span
  EXPECT_TRUE(m.keep[60][spine]);
  EXPECT_FALSE(m.keep[95][head]);  // extension: everything generated
  auto fails_with = [&](CompletionRequest q, const std::string& what) {
    try {
      build_mask(q, in, "clip.bvh");
      ADD_FAILURE() << "no error for " << what;
    } catch (const UserError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  CompletionRequest q;
  q.fills = {parse_span("2-4", "--fill")};
  fails_with(q, "outside the clip");
  q.fills = {parse_span("1-1.01", "--fill")};
  fails_with(q, "shorter than one frame");
  q.fills = {parse_span("90f-95f", "--fill")};
  fails_with(q, "outside the clip");
  q = {};
  q.extend_seconds = 0.01;
  fails_with(q, "shorter than one frame");
  q = {};
  q.auto_missing = true;  // every part has motion here
  fails_with(q, "nothing to do");
}

TEST(CompletionRequest, MissingPartsFindsUncapturedAndAtRestParts) {
  MotionClip c = wave_clip(30);
  c.parts[static_cast<int>(Part::LeftLeg)] = false;
  for (int f = 0; f < 30; ++f)
    for (int b : canonical_skeleton().bones_of(Part::RightHand)) c.rot(f, b) = glm::quat(1, 0, 0, 0);
  const PartMask m = missing_parts(c);
  EXPECT_TRUE(m[static_cast<int>(Part::LeftLeg)]);
  EXPECT_TRUE(m[static_cast<int>(Part::RightHand)]);
  EXPECT_FALSE(m[static_cast<int>(Part::LeftHand)]);
  EXPECT_FALSE(m[static_cast<int>(Part::Face)]);  // no channels: never "missing"
}
