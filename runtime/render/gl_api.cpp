#include "runtime/render/gl_api.h"

#include <cstdio>

#include "runtime/error.h"

namespace motus::render {

GlApi load_gl_api(GlProcLoader loader) {
  GlApi gl;
#define MOTUS_GL_LOAD(type, name)                                                  \
  gl.name = reinterpret_cast<type>(loader("gl" #name));                            \
  if (!gl.name) throw RuntimeError("OpenGL: the context lacks gl" #name " (need 3.3 core)");
  MOTUS_GL_FUNCTIONS(MOTUS_GL_LOAD)
#undef MOTUS_GL_LOAD
  GLint major = 0, minor = 0;
  gl.GetIntegerv(GL_MAJOR_VERSION, &major);
  gl.GetIntegerv(GL_MINOR_VERSION, &minor);
  auto str = [&](GLenum e) {
    const GLubyte* s = gl.GetString(e);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
  };
  gl.renderer = str(GL_RENDERER);
  gl.version = str(GL_VERSION);
  if (major * 10 + minor < 33)
    throw RuntimeError("OpenGL: context is " + gl.version + ", motus needs 3.3 core");
  return gl;
}

void check_gl(const GlApi& gl, const char* what) {
  GLenum err = gl.GetError();
  if (err != GL_NO_ERROR) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "0x%04x", err);
    throw RuntimeError(std::string(what) + ": GL error " + buf);
  }
}

}  // namespace motus::render
