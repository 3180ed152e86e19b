// The camera frames the avatar it has, not the default's proportions: the shipped VRM with a
// chibi head keeps its whole head in the upper-body shot, and the full shot shows the feet.
#include <gtest/gtest.h>

#include <filesystem>

#include "runtime/motion/skeleton.h"
#include "runtime/render/avatar.h"
#include "runtime/render/avatar_pose.h"
#include "runtime/render/renderer.h"
#include "tests/render/render_fixture.h"

using namespace motus;
using namespace motus::render;

namespace {

const std::string kChibi = std::string(MOTUS_SOURCE_DIR) + "/../shared/data/avatars/Godette_vrm_v4.vrm";

// Rows (from the top) that hold at least one avatar pixel (alpha > 0 on a transparent scene).
std::vector<int> covered_rows(const std::vector<uint8_t>& rgba, int w, int h) {
  std::vector<int> rows;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (rgba[(static_cast<size_t>(y) * w + x) * 4 + 3] > 0) {
        rows.push_back(y);
        break;
      }
  return rows;
}

std::vector<int> draw_rows(const Avatar& av, SceneOptions::Shot shot, int w, int h) {
  SceneOptions scene;
  scene.transparent = true;
  scene.ground = false;
  scene.shot = shot;
  Renderer r(rtest::osmesa(), av, w, h, scene);
  r.draw(rest_pose(), 0);
  std::vector<uint8_t> px;
  r.read_rgba(px);
  return covered_rows(px, w, h);
}

}  // namespace

TEST(CameraFraming, ABigHeadStaysInTheUpperBodyShot) {
  if (!std::filesystem::exists(kChibi)) GTEST_SKIP() << "no " << kChibi;
  const Avatar av = load_avatar(kChibi);
  const int w = 320, h = 180;
  const std::vector<int> rows = draw_rows(av, SceneOptions::Shot::Upper, w, h);
  ASSERT_FALSE(rows.empty());
  EXPECT_GT(rows.front(), 0) << "the top of the head touches the frame's edge (cut off)";
  EXPECT_LT(rows.front(), h / 4) << "the shot should still be close on the upper body";
}

TEST(CameraFraming, TheFullShotShowsHeadAndFeet) {
  const Avatar av = make_default_avatar();
  const int w = 320, h = 180;
  const std::vector<int> full = draw_rows(av, SceneOptions::Shot::Full, w, h);
  const std::vector<int> upper = draw_rows(av, SceneOptions::Shot::Upper, w, h);
  ASSERT_FALSE(full.empty());
  ASSERT_FALSE(upper.empty());
  EXPECT_GT(full.front(), 0);
  EXPECT_LT(full.back(), h - 1) << "the feet reach the bottom edge (cut off)";
  EXPECT_EQ(upper.back(), h - 1) << "the upper-body shot runs off the bottom (legs cut), as it should";
}
