// A camera that keeps the avatar framed: it sizes the shot from the hips (upper body) or the
// soles (full body) to the top of the head, as far above the Head bone as this avatar's mesh
// reaches (a chibi VRM's head is three times the default's), and follows it with exponential
// smoothing so gestures do not shake the picture. Offline renders step it with the clip's fixed
// frame time (deterministic).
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
  explicit FramingCamera(float framing = 1.0f, bool follow = true, bool full_body = false)
      : framing_(framing), follow_(follow), full_(full_body) {}
  // The avatar's extent at rest: how far its mesh reaches above the Head bone and below the
  // lowest foot bone, metres (defaults suit the default avatar).
  void set_extent(float above_head, float below_feet) {
    above_head_ = above_head;
    below_feet_ = below_feet;
  }
  // bone_positions: canonical bone world positions of the posed avatar. dt <= 0 snaps.
  CameraView update(const std::vector<glm::vec3>& bone_positions, double dt, float aspect);
  void reset() { initialised_ = false; }

 private:
  float framing_;
  bool follow_, full_;
  float above_head_ = 0.22f, below_feet_ = 0.08f;
  bool initialised_ = false;
  glm::vec3 target_{0.0f};
  float span_ = 1.0f;
};

}  // namespace motus::render
