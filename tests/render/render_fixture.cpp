#include "tests/render/render_fixture.h"

#include <opencv2/imgproc.hpp>

#include "runtime/render/avatar_pose.h"

namespace motus::render::rtest {

GlContext& osmesa() {
  static std::unique_ptr<GlContext> ctx = create_osmesa_context();
  ctx->make_current();
  return *ctx;
}

cv::Mat to_mat(const std::vector<uint8_t>& rgba, int w, int h) {
  cv::Mat m(h, w, CV_8UC4, const_cast<uint8_t*>(rgba.data()));
  cv::Mat bgra;
  cv::cvtColor(m, bgra, cv::COLOR_RGBA2BGRA);
  return bgra;
}

Pose pose_with(const char* bone, glm::vec3 axis, float degrees, Pose base) {
  base.rotations[bone_index(bone)] = glm::angleAxis(glm::radians(degrees), glm::normalize(axis)) *
                                     base.rotations[bone_index(bone)];
  return base;
}

}  // namespace motus::render::rtest

// Mesa (llvmpipe, GLX) and GLFW keep small allocations alive until exit by design; the ASan
// rerun would otherwise fail every render test on them. Leaks in motus code still report.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libOSMesa.so\nleak:libLLVM\nleak:libGLX_mesa.so\nleak:swrast_dri.so\nleak:libgallium\n"
         "leak:libglfw.so\nleak:libX11.so\nleak:libglapi.so\n";
}
