// Headless back end. OSMesa's own colour buffer is only a placeholder: the renderer draws into
// an FBO, as it does in a window, and reads that back.
#include <vector>

#include "runtime/error.h"
#include "runtime/render/gl_context.h"
#include "runtime/render/osmesa_raw.h"

namespace motus::render {
namespace {

class OsMesaContext final : public GlContext {
 public:
  OsMesaContext() : placeholder_(4 * 4 * 4) {
    ctx_ = osmesa::create_core_context();
    if (!ctx_) throw RuntimeError("OSMesa: could not load libOSMesa.so.8 or create an OpenGL 3.3 core context");
    make_current();
    gl_ = load_gl_api(&osmesa::proc_address);
  }
  ~OsMesaContext() override {
    if (ctx_) osmesa::destroy(ctx_);
  }
  void make_current() override {
    if (!osmesa::make_current(ctx_, placeholder_.data(), 4, 4))
      throw RuntimeError("OSMesa: could not make the context current");
  }
  const GlApi& gl() const override { return gl_; }
  std::string backend() const override { return "osmesa"; }

 private:
  void* ctx_ = nullptr;
  std::vector<unsigned char> placeholder_;
  GlApi gl_;
};

}  // namespace

std::unique_ptr<GlContext> create_osmesa_context() { return std::make_unique<OsMesaContext>(); }

}  // namespace motus::render
