#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "runtime/render/renderer.h"
#include "tests/render/render_fixture.h"

using namespace motus;
using namespace motus::render;

TEST(RenderSmoke, DefaultAvatarDraws) {
  GlContext& ctx = rtest::osmesa();
  Renderer r(ctx, make_default_avatar(), 640, 360);
  Pose p = rest_pose();
  p = rtest::pose_with("LeftUpperArm", {0, 0, 1}, -60, p);
  p = rtest::pose_with("RightUpperArm", {0, 0, 1}, 50, p);
  p = rtest::pose_with("RightLowerArm", {0, 1, 0}, -70, p);
  p = rtest::pose_with("Head", {0, 1, 0}, 25, p);
  r.draw(p, 0);
  std::vector<uint8_t> px;
  r.read_rgba(px);
  if (const char* out = std::getenv("MOTUS_RENDER_DUMP")) cv::imwrite(out, rtest::to_mat(px, 640, 360));
  ASSERT_EQ(px.size(), 640u * 360 * 4);
}
