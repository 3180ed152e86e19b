#include "runtime/render/live_window.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>

#include "runtime/motion/clip.h"
#include "runtime/render/glfw_context.h"
#include "runtime/render/renderer.h"

namespace motus::render {

struct LiveWindow::Impl {
  GlfwContext ctx;
  Renderer renderer;
  std::chrono::steady_clock::time_point last{};
  bool first = true;
  double own_fps = 0;
  Impl(const LiveWindowOptions& o)
      : ctx(o.width, o.height, o.title, true, o.vsync),
        renderer(ctx, avatar_or_default(o.avatar), o.width, o.height, o.scene) {}
};

LiveWindow::LiveWindow(const LiveWindowOptions& options) : impl_(std::make_unique<Impl>(options)) {}
LiveWindow::~LiveWindow() = default;

void LiveWindow::show(const Pose& pose, const LiveStats& stats, const FaceWeights& face) {
  Impl& s = *impl_;
  s.ctx.make_current();
  const auto now = std::chrono::steady_clock::now();
  const double dt = s.first ? 0.0 : std::chrono::duration<double>(now - s.last).count();
  if (dt > 0) s.own_fps = s.own_fps == 0 ? 1.0 / dt : 0.9 * s.own_fps + 0.1 / dt;
  s.last = now;
  s.first = false;

  int fw = 0, fh = 0;
  s.ctx.framebuffer_size(fw, fh);
  if (fw > 0 && fh > 0) s.renderer.resize(fw, fh);
  s.renderer.draw(pose, std::min(dt, 0.1), face);
  char line[256];
  std::snprintf(line, sizeof line, "latency %.0f ms   misses %lld   fps %.1f   emotion %s",
                stats.latency_ms, static_cast<long long>(stats.misses), stats.fps > 0 ? stats.fps : s.own_fps,
                stats.emotion.empty() ? "-" : stats.emotion.c_str());
  // Along the bottom edge, over the floor: the camera frames the head at the top. Sized to the
  // window (the font is about 6 px a character and 12 px a line at scale 1); the key help only
  // where it fits.
  const int w = s.renderer.width(), h = s.renderer.height();
  const char* help = "   [1-9,0] emotion  [Esc] quit";
  if (6.0f * static_cast<float>(std::strlen(line) + std::strlen(help)) <= w - 28.0f)
    std::strncat(line, help, sizeof line - std::strlen(line) - 1);
  const float scale = std::clamp((w - 28.0f) / (6.0f * static_cast<float>(std::strlen(line))), 0.8f, 1.6f);
  s.renderer.draw_text(line, 14, static_cast<float>(h) - 14 - 12 * scale, scale, glm::vec4(1.0f));
  if (fw > 0 && fh > 0) s.renderer.present(fw, fh);
  s.ctx.swap();
  s.ctx.poll();
}

std::vector<LiveKey> LiveWindow::poll_keys() {
  impl_->ctx.poll();
  std::vector<LiveKey> out;
  for (int key : impl_->ctx.take_keys()) {
    LiveKey k;
    k.glfw_key = key;
    if (key >= GLFW_KEY_1 && key <= GLFW_KEY_9) {
      k.kind = LiveKey::kEmotion;
      k.emotion = key - GLFW_KEY_1;
    } else if (key == GLFW_KEY_0) {
      k.kind = LiveKey::kEmotion;
      k.emotion = 9;
    } else if (key == GLFW_KEY_ESCAPE || key == GLFW_KEY_Q) {
      k.kind = LiveKey::kQuit;
    }
    out.push_back(k);
  }
  return out;
}

bool LiveWindow::should_close() const { return impl_->ctx.should_close(); }

std::vector<unsigned char> LiveWindow::read_rgba(int& width, int& height) {
  std::vector<unsigned char> px;
  impl_->ctx.make_current();
  impl_->renderer.read_rgba(px);
  width = impl_->renderer.width();
  height = impl_->renderer.height();
  return px;
}

}  // namespace motus::render
