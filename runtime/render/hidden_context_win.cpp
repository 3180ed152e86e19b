// Windows: the headless back end is a hidden GLFW window (a WGL context from the GPU driver, or
// Mesa's where it is installed); Windows has no OSMesa. The renderer draws into its own FBO as
// always, so the window's size does not matter.
#include "runtime/error.h"
#include "runtime/render/gl_context.h"
#include "runtime/render/glfw_context.h"

namespace motus::render {

std::unique_ptr<GlContext> create_osmesa_context() {
  try {
    return std::make_unique<GlfwContext>(16, 16, "motus (offscreen)", /*visible=*/false, /*vsync=*/false);
  } catch (const RuntimeError& e) {
    throw RuntimeError(std::string("offscreen OpenGL: ") + e.what());
  }
}

}  // namespace motus::render
