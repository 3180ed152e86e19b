// The GLFW back end renders a frame. Needs a display: without DISPLAY the test re-runs itself
// under `xvfb-run -a` (so plain `ctest` works headless); with neither it is skipped, loudly.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "runtime/render/avatar_pose.h"
#include "runtime/render/live_window.h"
#include "tests/render/render_fixture.h"

using namespace motus;
using namespace motus::render;

namespace {

bool have_program(const char* name) {
  std::string cmd = std::string("command -v ") + name + " >/dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}

}  // namespace

TEST(RenderWindow, GlfwDrawsAFrameWithOverlay) {
  const char* display = std::getenv("DISPLAY");
  if (!display || !*display) {
    if (std::getenv("MOTUS_UNDER_XVFB")) FAIL() << "xvfb-run started us without a DISPLAY";
    if (!have_program("xvfb-run")) GTEST_SKIP() << "no DISPLAY and no xvfb-run";
    char self[4096];
    const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    ASSERT_GT(n, 0);
    self[n] = 0;
    // The GLX driver is dlclose()d at glfwTerminate, so LeakSanitizer cannot even name the frames
    // of its exit-time allocations; leak checking stays on for every other render test.
    const std::string cmd = std::string("MOTUS_UNDER_XVFB=1 ASAN_OPTIONS=detect_leaks=0 xvfb-run -a '") + self +
                            "' --gtest_filter=RenderWindow.GlfwDrawsAFrameWithOverlay";
    const int rc = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(rc));
    EXPECT_EQ(WEXITSTATUS(rc), 0) << "the window test failed under xvfb-run (see its output above)";
    return;
  }
  LiveWindowOptions o;
  o.width = 320;
  o.height = 180;
  o.vsync = false;
  LiveWindow win(o);
  Pose p = rtest::pose_with("RightUpperArm", {0, 0, 1}, 60, rest_pose());
  LiveStats stats;
  stats.latency_ms = 123;
  stats.misses = 4;
  stats.fps = 30;
  stats.emotion = "happy";
  win.show(p, stats);
  win.show(p, stats);
  int w = 0, h = 0;
  const auto px = win.read_rgba(w, h);
  ASSERT_EQ(w, 320);
  ASSERT_EQ(h, 180);
  // The shirt (saturated blue) in the middle, white overlay text in the bottom band, clear of the
  // head the camera frames at the top.
  int shirt = 0, text = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const uint8_t* c = &px[(static_cast<size_t>(y) * w + x) * 4];
      if (c[2] > c[0] + 60) ++shirt;
      if (y > h - 30 && c[0] > 240 && c[1] > 240 && c[2] > 240) ++text;
    }
  EXPECT_GT(shirt, 500);
  EXPECT_GT(text, 30);
  EXPECT_TRUE(win.poll_keys().empty());
}
