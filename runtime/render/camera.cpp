#include "runtime/render/camera.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "runtime/motion/skeleton.h"

namespace motus::render {

CameraView FramingCamera::update(const std::vector<glm::vec3>& bones, double dt, float aspect) {
  const int hips = bone_index("Hips"), head = bone_index("Head"), chest = bone_index("UpperChest");
  const glm::vec3 top = bones[head] + glm::vec3(0, above_head_, 0);
  glm::vec3 h = bones[hips];
  float margin = 0.45f;  // upper body: the shot runs on below the hips a little
  if (full_) {
    float low = h.y;
    for (const char* b : {"LeftFoot", "RightFoot", "LeftToes", "RightToes"})
      if (const int i = bone_index(b); i >= 0) low = std::min(low, bones[i].y);
    h.y = low - below_feet_ - 0.05f;
    margin = 0.15f;
  }
  // Aim between the bottom of the shot and the top of the head, at the chest's depth.
  glm::vec3 goal(0.5f * (bones[hips].x + bones[chest].x), 0.5f * (h.y + top.y) - (full_ ? 0.0f : 0.10f),
                 0.5f * (bones[hips].z + bones[chest].z));
  float goal_span = std::max(0.6f, (top.y - h.y) + margin) * framing_;
  if (!initialised_ || dt <= 0) {
    target_ = goal;
    span_ = goal_span;
    initialised_ = true;
  } else if (follow_) {
    const float a = 1.0f - static_cast<float>(std::exp(-dt / 0.6));   // position: 0.6 s time constant
    const float s = 1.0f - static_cast<float>(std::exp(-dt / 1.5));   // zoom: slower still
    target_ += (goal - target_) * a;
    span_ += (goal_span - span_) * s;
  }
  if (follow_) {
    // The smoothing lags a fast move (a jump, a stoop): never let the shot's top or bottom leave
    // the frame while it catches up.
    const float need = top.y - h.y + 0.5f * margin * framing_;
    if (span_ < need) span_ = need;
    const float half_span = 0.5f * span_;
    if (top.y + 0.02f > target_.y + half_span) target_.y = top.y + 0.02f - half_span;
    if (h.y < target_.y - half_span) target_.y = h.y + half_span;
  }
  const float fov = glm::radians(28.0f);
  // Fit the span vertically, and the arms' reach (about 1.7 x span) horizontally on narrow frames.
  float half = 0.5f * span_;
  if (aspect < 1.25f) half *= 1.25f / std::max(aspect, 0.3f);
  const float dist = half / std::tan(0.5f * fov);
  CameraView cam;
  cam.target = target_;
  cam.eye = target_ + glm::vec3(0.0f, 0.06f * span_, dist);
  cam.view = glm::lookAt(cam.eye, target_, glm::vec3(0, 1, 0));
  cam.proj = glm::perspective(fov, aspect, 0.05f, 50.0f);
  return cam;
}

}  // namespace motus::render
