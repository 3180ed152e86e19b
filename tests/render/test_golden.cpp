// Golden images: a fixed pose rendered headless must match its committed reference within a
// tolerance (llvmpipe rounding may differ slightly between Mesa builds), and a different pose
// must not. Regenerate with MOTUS_UPDATE_GOLDEN=1 after an intended visual change.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "runtime/render/renderer.h"
#include "tests/render/render_fixture.h"

using namespace motus;
using namespace motus::render;

namespace {

const std::string kGolden = std::string(MOTUS_SOURCE_DIR) + "/tests/render/golden/gesture_320x180.png";

Pose gesture_pose() {
  Pose p = rest_pose();
  p = rtest::pose_with("LeftUpperArm", {0, 0, 1}, -55, p);
  p = rtest::pose_with("LeftLowerArm", {0, 1, 0}, 60, p);
  p = rtest::pose_with("RightUpperArm", {0, 0, 1}, 70, p);
  p = rtest::pose_with("Head", {0, 1, 0}, 20, p);
  return p;
}

cv::Mat render_pose(const Pose& pose) {
  Renderer r(rtest::osmesa(), make_default_avatar(), 320, 180);
  r.draw(pose, 0);
  std::vector<uint8_t> px;
  r.read_rgba(px);
  return rtest::to_mat(px, 320, 180);
}

struct Diff {
  double mean;        // mean absolute difference per channel (0..255)
  double far_share;   // share of pixels with a channel off by more than 40
};

Diff compare(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  Diff r{cv::mean(d)[0] / 3 + cv::mean(d)[1] / 3 + cv::mean(d)[2] / 3, 0};
  int far = 0;
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) {
      const cv::Vec4b v = d.at<cv::Vec4b>(y, x);
      if (std::max({v[0], v[1], v[2]}) > 40) ++far;
    }
  r.far_share = static_cast<double>(far) / (d.rows * d.cols);
  return r;
}

}  // namespace

TEST(RenderGolden, SamePoseMatchesReference) {
  const cv::Mat img = render_pose(gesture_pose());
  if (std::getenv("MOTUS_UPDATE_GOLDEN")) {
    std::filesystem::create_directories(std::filesystem::path(kGolden).parent_path());
    ASSERT_TRUE(cv::imwrite(kGolden, img));
  }
  const cv::Mat ref = cv::imread(kGolden, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(ref.empty()) << kGolden;
  ASSERT_EQ(ref.size(), img.size());
  ASSERT_EQ(ref.type(), img.type());
  const Diff d = compare(img, ref);
  EXPECT_LT(d.mean, 1.0);
  EXPECT_LT(d.far_share, 0.002);
}

TEST(RenderGolden, DifferentPoseDoesNotMatch) {
  Pose other = gesture_pose();
  other = rtest::pose_with("RightLowerArm", {0, 1, 0}, -80, other);
  other = rtest::pose_with("Head", {0, 1, 0}, -40, other);
  const cv::Mat ref = cv::imread(kGolden, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(ref.empty()) << kGolden;
  const Diff d = compare(render_pose(other), ref);
  EXPECT_GT(d.far_share, 0.004);
}

TEST(RenderGolden, TransparentBackgroundKeepsAlpha) {
  SceneOptions scene;
  scene.transparent = true;
  Renderer r(rtest::osmesa(), make_default_avatar(), 160, 90, scene);
  r.draw(gesture_pose(), 0);
  std::vector<uint8_t> px;
  r.read_rgba(px);
  EXPECT_EQ(px[3], 0) << "corner pixel must be transparent";
  const size_t centre = (45 * 160 + 80) * 4;
  EXPECT_EQ(px[centre + 3], 255) << "the avatar's chest must be opaque";
}
