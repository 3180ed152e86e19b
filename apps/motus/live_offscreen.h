// `motus live --render-offscreen`: draws the live motion headless (OSMesa, the same Renderer as
// `motus render`) on its own thread, reading each frame back like a video writer or a capture
// card would, so a latency measurement pays the real rendering cost on the same cores. It
// takes poses through a small PoseQueue and always draws the newest: a slow renderer drops
// frames (counted), it never slows the motion.
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "runtime/stream/latency_stats.h"
#include "runtime/stream/pose_stream.h"

namespace motus::cli {

struct OffscreenStats {
  int64_t frames_drawn = 0;
  int64_t poses_skipped = 0;  // published but never drawn (the renderer was behind)
  LatencySummary draw;        // draw + read-back per frame
};

class OffscreenLiveRender : public PoseSink {
 public:
  // `avatar`: "" = the built-in one. `frames_dir`: also write every drawn frame as PNG ("" = no).
  OffscreenLiveRender(const std::string& avatar, int width, int height, const std::string& frames_dir = "");
  ~OffscreenLiveRender() override;
  void on_pose(const TimedPose& pose) override { queue_.push(pose); }
  void on_end() override { queue_.close(); }
  // Waits for the render thread (after the stream ended) and returns its figures; rethrows
  // the thread's error.
  OffscreenStats finish();

 private:
  void run();
  std::string avatar_, frames_dir_;
  int width_, height_;
  PoseQueue queue_{8};
  LatencyStats draw_;
  std::atomic<int64_t> drawn_{0};
  std::string error_;
  std::thread thread_;
};

}  // namespace motus::cli
