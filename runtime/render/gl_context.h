// A current-able OpenGL 3.3 core context: the one thing that differs between the headless
// (OSMesa) and windowed (GLFW) back ends. The renderer draws into its own framebuffer object
// either way, so the drawing code is identical.
#pragma once
#include <memory>
#include <string>

#include "runtime/render/gl_api.h"

namespace motus::render {

class GlContext {
 public:
  virtual ~GlContext() = default;
  virtual void make_current() = 0;
  virtual const GlApi& gl() const = 0;
  virtual std::string backend() const = 0;  // "osmesa" or "glfw"
};

// Headless context from Mesa's OSMesa (llvmpipe). Throws RuntimeError when unavailable.
std::unique_ptr<GlContext> create_osmesa_context();

}  // namespace motus::render
