#include "runtime/render/glfw_context.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <atomic>
#include <mutex>

#include "runtime/error.h"

namespace motus::render {
namespace {

// GLFW's library state is process-wide; windows share one init, released with the last one.
std::mutex g_glfw_mutex;
int g_glfw_users = 0;
std::string g_glfw_error;

void on_error(int, const char* description) { g_glfw_error = description ? description : "unknown"; }

void* glfw_proc(const char* name) { return reinterpret_cast<void*>(glfwGetProcAddress(name)); }

void on_key(GLFWwindow* w, int key, int, int action, int) {
  if (action != GLFW_PRESS) return;
  auto* self = static_cast<std::vector<int>*>(glfwGetWindowUserPointer(w));
  if (self) self->push_back(key);
}

}  // namespace

GlfwContext::GlfwContext(int width, int height, const std::string& title, bool visible, bool vsync) {
  {
    std::lock_guard<std::mutex> lock(g_glfw_mutex);
    if (g_glfw_users == 0) {
      glfwSetErrorCallback(on_error);
      if (!glfwInit())
        throw RuntimeError("GLFW: cannot initialise (" + g_glfw_error +
                           "); a window needs a display: set DISPLAY or run under xvfb-run -a");
    }
    ++g_glfw_users;
  }
  glfwDefaultWindowHints();
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, visible ? GLFW_TRUE : GLFW_FALSE);
  glfwWindowHint(GLFW_DEPTH_BITS, 0);  // the renderer has its own depth buffer
  window_ = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
  if (!window_) {
    std::string err = g_glfw_error;
    std::lock_guard<std::mutex> lock(g_glfw_mutex);
    if (--g_glfw_users == 0) glfwTerminate();
    throw RuntimeError("GLFW: cannot open a window with an OpenGL 3.3 core context (" + err + ")");
  }
  glfwSetWindowUserPointer(window_, &keys_);
  glfwSetKeyCallback(window_, on_key);
  make_current();
  glfwSwapInterval(vsync ? 1 : 0);
  gl_ = load_gl_api(&glfw_proc);
}

GlfwContext::~GlfwContext() {
  glfwDestroyWindow(window_);
  std::lock_guard<std::mutex> lock(g_glfw_mutex);
  if (--g_glfw_users == 0) glfwTerminate();
}

void GlfwContext::make_current() { glfwMakeContextCurrent(window_); }
void GlfwContext::swap() { glfwSwapBuffers(window_); }
void GlfwContext::poll() { glfwPollEvents(); }
bool GlfwContext::should_close() const { return glfwWindowShouldClose(window_); }
void GlfwContext::framebuffer_size(int& w, int& h) const { glfwGetFramebufferSize(window_, &w, &h); }

std::vector<int> GlfwContext::take_keys() {
  std::vector<int> out;
  out.swap(keys_);
  return out;
}

}  // namespace motus::render
