// A GLFW window that shows the avatar following live poses, with a small stats overlay
// (latency, misses, fps). `motus live --window` owns the loop: it calls
// `show(pose, stats)` once per frame and reads the keys the user pressed from `poll_keys()`.
// Everything here must be called from the thread that created the window.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "runtime/motion/face_weights.h"
#include "runtime/render/render_options.h"

namespace motus {
struct Pose;
}

namespace motus::render {

struct LiveStats {
  double latency_ms = 0;  // speech-in to pose-on-screen
  int64_t misses = 0;     // frames the scheduler could not deliver in time
  double fps = 0;         // measured by the caller; <= 0 = let the window measure its own
  std::string emotion;    // shown in the overlay ("neutral", ...)
};

struct LiveKey {
  enum Kind { kEmotion, kQuit, kOther } kind = kOther;
  int emotion = -1;  // 0..9 for the digit keys 1..9,0 (kEmotion)
  int glfw_key = 0;  // the raw GLFW key code
};

struct LiveWindowOptions {
  int width = 960;
  int height = 540;
  std::string title = "motus live";
  std::string avatar;  // empty = default avatar
  SceneOptions scene;
  bool vsync = true;
};

class LiveWindow {
 public:
  // Throws RuntimeError when no display can be opened (e.g. DISPLAY unset: run under xvfb-run).
  explicit LiveWindow(const LiveWindowOptions& options);
  ~LiveWindow();
  LiveWindow(const LiveWindow&) = delete;
  LiveWindow& operator=(const LiveWindow&) = delete;

  // Draws `pose` and `face` with the overlay (along the bottom, clear of the face) and presents
  // it; processes window events.
  void show(const Pose& pose, const LiveStats& stats, const FaceWeights& face = {});
  // Keys pressed since the last call (digits 1-9,0 -> emotion 0-9; Esc/Q -> quit).
  std::vector<LiveKey> poll_keys();
  bool should_close() const;
  // The last presented frame as RGBA rows top-down (for tests and screenshots).
  std::vector<unsigned char> read_rgba(int& width, int& height);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace motus::render
