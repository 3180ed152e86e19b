// Shared helpers for the render tests: one OSMesa context per test binary run.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "runtime/motion/clip.h"
#include "runtime/render/gl_context.h"

namespace motus::render::rtest {

GlContext& osmesa();
cv::Mat to_mat(const std::vector<uint8_t>& rgba, int w, int h);  // BGRA copy
Pose pose_with(const char* bone, glm::vec3 axis, float degrees, Pose base);

}  // namespace motus::render::rtest
