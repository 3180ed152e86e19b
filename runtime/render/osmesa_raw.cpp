// libOSMesa is opened on first use rather than linked: it pulls in libLLVM, whose relocation
// would otherwise slow the start of every motus command, rendering or not.
#include "runtime/render/osmesa_raw.h"

#include <GL/osmesa.h>
#include <dlfcn.h>

namespace motus::render::osmesa {
namespace {

struct Api {
  decltype(&OSMesaCreateContextAttribs) create = nullptr;
  decltype(&OSMesaMakeCurrent) make_current = nullptr;
  decltype(&OSMesaDestroyContext) destroy = nullptr;
  decltype(&OSMesaGetProcAddress) proc = nullptr;
  bool ok = false;
};

const Api& api() {
  // Loaded once per process; the library stays resident like a linked one would.
  static const Api a = [] {
    Api r;
    void* lib = dlopen("libOSMesa.so.8", RTLD_NOW | RTLD_LOCAL);
    if (!lib) lib = dlopen("libOSMesa.so", RTLD_NOW | RTLD_LOCAL);
    if (!lib) return r;
    r.create = reinterpret_cast<decltype(r.create)>(dlsym(lib, "OSMesaCreateContextAttribs"));
    r.make_current = reinterpret_cast<decltype(r.make_current)>(dlsym(lib, "OSMesaMakeCurrent"));
    r.destroy = reinterpret_cast<decltype(r.destroy)>(dlsym(lib, "OSMesaDestroyContext"));
    r.proc = reinterpret_cast<decltype(r.proc)>(dlsym(lib, "OSMesaGetProcAddress"));
    r.ok = r.create && r.make_current && r.destroy && r.proc;
    return r;
  }();
  return a;
}

}  // namespace

void* create_core_context() {
  if (!api().ok) return nullptr;
  const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0, OSMESA_STENCIL_BITS, 0,
                         OSMESA_PROFILE, OSMESA_CORE_PROFILE, OSMESA_CONTEXT_MAJOR_VERSION, 3,
                         OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
  return api().create(attribs, nullptr);
}

bool make_current(void* ctx, unsigned char* rgba, int width, int height) {
  return api().make_current(static_cast<OSMesaContext>(ctx), rgba, GL_UNSIGNED_BYTE, width, height);
}

void destroy(void* ctx) { api().destroy(static_cast<OSMesaContext>(ctx)); }

void* proc_address(const char* name) { return reinterpret_cast<void*>(api().proc(name)); }

}  // namespace motus::render::osmesa
