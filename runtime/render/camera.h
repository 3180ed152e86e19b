// A camera that keeps the upper body framed: it aims at the chest, sizes the shot from the
// hips to above the head, and follows the avatar with exponential smoothing so gestures do not
// shake the picture. Offline renders step it with the clip's fixed frame time (deterministic).
#pragma once
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

namespace motus::render {

struct CameraView {
  glm::mat4 view{1.0f}, proj{1.0f};
  glm::vec3 eye{0.0f}, target{0.0f};
};

class FramingCamera {
 public:
  explicit FramingCamera(float framing = 1.0f, bool follow = true) : framing_(framing), follow_(follow) {}
  // bone_positions: canonical bone world positions of the posed avatar. dt <= 0 snaps.
  CameraView update(const std::vector<glm::vec3>& bone_positions, double dt, float aspect);
  void reset() { initialised_ = false; }

 private:
  float framing_;
  bool follow_;
  bool initialised_ = false;
  glm::vec3 target_{0.0f};
  float span_ = 1.0f;
};

}  // namespace motus::render
