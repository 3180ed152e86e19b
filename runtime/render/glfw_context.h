// Windowed back end: a GLFW window with a 3.3 core context. The renderer draws offscreen as
// always and blits into the window's framebuffer.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "runtime/render/gl_context.h"

struct GLFWwindow;

namespace motus::render {

class GlfwContext final : public GlContext {
 public:
  // Throws RuntimeError when GLFW cannot open a display or a 3.3 core context.
  GlfwContext(int width, int height, const std::string& title, bool visible, bool vsync);
  ~GlfwContext() override;
  void make_current() override;
  const GlApi& gl() const override { return gl_; }
  std::string backend() const override { return "glfw"; }

  void swap();
  void poll();
  bool should_close() const;
  void framebuffer_size(int& w, int& h) const;
  // Keys pressed since the last call (GLFW key codes).
  std::vector<int> take_keys();

 private:
  GLFWwindow* window_ = nullptr;
  GlApi gl_;
  std::vector<int> keys_;
};

}  // namespace motus::render
