#include "runtime/render/osmesa_raw.h"

#include <GL/osmesa.h>

namespace motus::render::osmesa {

void* create_core_context() {
  const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0, OSMESA_STENCIL_BITS, 0,
                         OSMESA_PROFILE, OSMESA_CORE_PROFILE, OSMESA_CONTEXT_MAJOR_VERSION, 3,
                         OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
  return OSMesaCreateContextAttribs(attribs, nullptr);
}

bool make_current(void* ctx, unsigned char* rgba, int width, int height) {
  return OSMesaMakeCurrent(static_cast<OSMesaContext>(ctx), rgba, GL_UNSIGNED_BYTE, width, height);
}

void destroy(void* ctx) { OSMesaDestroyContext(static_cast<OSMesaContext>(ctx)); }

void* proc_address(const char* name) { return reinterpret_cast<void*>(OSMesaGetProcAddress(name)); }

}  // namespace motus::render::osmesa
