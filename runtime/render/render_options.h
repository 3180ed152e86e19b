// Scene settings shared by the offscreen renderer, video output and the live window.
#pragma once
#include <glm/vec4.hpp>

namespace motus::render {

struct SceneOptions {
  glm::vec4 background{0.86f, 0.88f, 0.91f, 1.0f};  // linear-ish sRGB; alpha 0 = transparent PNGs
  bool transparent = false;  // clear alpha to 0 and hide the ground plane (contact shadow stays)
  bool ground = true;        // ground plane with a soft contact shadow
  bool follow = true;        // camera follows the upper body (smoothed); false = fixed framing
  float framing = 1.0f;      // >1 shows more around the subject, <1 closer
  // What the camera keeps in the frame: the upper body (hips to the top of the head, the
  // talking-head shot) or the whole body (soles to the top of the head).
  enum class Shot { Upper, Full } shot = Shot::Upper;
  // Multisamples for the offscreen target (0/1 = none). Off by default: on llvmpipe 4x costs
  // about as much as the rest of the frame; offline video turns it on (VideoOptions).
  int msaa = 1;
};

}  // namespace motus::render
