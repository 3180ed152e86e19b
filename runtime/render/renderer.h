// The one renderer: draws a posed avatar, the ground with its contact shadow and an optional
// text overlay into its own framebuffer object, then reads it back (headless) or blits it to
// the window. The same code runs on the OSMesa and the GLFW back ends.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "runtime/motion/clip.h"
#include "runtime/render/avatar.h"
#include "runtime/render/avatar_pose.h"
#include "runtime/render/camera.h"
#include "runtime/render/gl_context.h"
#include "runtime/render/render_options.h"

namespace motus::render {

class Renderer {
 public:
  // `ctx` must outlive the renderer and be current on the calling thread.
  Renderer(GlContext& ctx, const Avatar& avatar, int width, int height, const SceneOptions& scene = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  void resize(int width, int height);
  int width() const { return width_; }
  int height() const { return height_; }

  // Poses the avatar, sets its face (the presets' morph targets; an invalid `face` = neutral) and
  // draws the scene. `dt` (seconds since the previous frame) smooths the camera; dt <= 0
  // re-frames immediately.
  void draw(const Pose& pose, double dt, const FaceWeights& face = {});
  // Draws text (after draw(), before read/present) at pixel (x, y) from the top-left.
  void draw_text(const std::string& text, float x, float y, float scale, const glm::vec4& color);
  // The drawn frame as RGBA, rows top-down (resolves multisampling first).
  void read_rgba(std::vector<uint8_t>& out);
  // Copies the frame to the context's default framebuffer (a window) of the given size.
  void present(int framebuffer_width, int framebuffer_height);

  // The GPU's skinned positions of one mesh's vertices for `pose` and `face` (transform feedback
  // of the real vertex shader), for tests.
  std::vector<glm::vec3> gpu_skinned_positions(const Pose& pose, int mesh, const FaceWeights& face = {});

  const PosedAvatar& posed() const { return posed_; }
  const CameraView& camera() const { return camera_view_; }
  const Avatar& avatar() const { return avatar_; }

 private:
  struct Gpu;
  void create_targets();
  void destroy_targets();
  void upload_joints();
  void upload_face(const FaceWeights& face);
  void draw_avatar(bool blended);
  void draw_ground();
  void resolve();

  GlContext& ctx_;
  const GlApi& gl_;
  Avatar avatar_;
  SceneOptions scene_;
  int width_, height_;
  FramingCamera camera_;
  CameraView camera_view_;
  PosedAvatar posed_;
  std::unique_ptr<Gpu> gpu_;
};

}  // namespace motus::render
