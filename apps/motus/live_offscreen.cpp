#include "live_offscreen.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>


#ifdef _WIN32
#include <stb_image_write.h>  // compiled with tinygltf's implementation (cmake/windows_deps.cmake)
#else
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#endif

#include "runtime/error.h"
#include "runtime/thread_priority.h"
#include "runtime/render/avatar.h"
#include "runtime/render/gl_context.h"
#include "runtime/render/renderer.h"
#include "runtime/render/video.h"

namespace motus::cli {

OffscreenLiveRender::OffscreenLiveRender(const std::string& avatar, int width, int height, const std::string& frames_dir)
    : avatar_(avatar), frames_dir_(frames_dir), width_(width), height_(height) {
  if (!frames_dir_.empty()) std::filesystem::create_directories(frames_dir_);
  thread_ = std::thread([this] { run(); });
}

OffscreenLiveRender::~OffscreenLiveRender() {
  queue_.close();
  if (thread_.joinable()) thread_.join();
}

void OffscreenLiveRender::run() {
  // The motion comes first: on a busy machine this thread, not the model's, gives way (it
  // draws the newest pose whenever it gets to run). Linux applies nice per thread.
  lower_this_thread_priority(10);
  try {
    // The GL context belongs to this thread: created and made current here.
    auto ctx = render::create_osmesa_context();
    ctx->make_current();
    const render::Avatar avatar = render::avatar_or_default(avatar_);
    // No multisampling live: on llvmpipe MSAA 4 makes a 720p frame cost 26 ms instead of 7, and
    // with the renderer drawing nearly every frame that took enough of two cores to make the model
    // miss deadlines (docs/live.md, "Live latency budget"). Offline video keeps MSAA.
    render::SceneOptions scene = render::video_scene();
    scene.msaa = 1;
    render::Renderer r(*ctx, avatar, width_, height_, scene);
    std::vector<uint8_t> rgba;
    TimedPose tp, newer;
    double last_time = -1;
    while (queue_.pop_wait(tp, 0.5) || !queue_.closed()) {
      if (tp.pose.rotations.empty()) continue;  // timed out before the first pose
      if (queue_.pop_latest(newer)) tp = std::move(newer);
      const auto t0 = std::chrono::steady_clock::now();
      r.draw(tp.pose, last_time < 0 ? 0.0 : tp.time - last_time, tp.face);
      r.read_rgba(rgba);
      draw_.add(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      last_time = tp.time;
      const int64_t n = drawn_.fetch_add(1) + 1;
      if (!frames_dir_.empty()) {
        char name[64];
        std::snprintf(name, sizeof name, "/frame_%06lld.png", static_cast<long long>(n - 1));
#ifdef _WIN32
        for (size_t i = 0, j = 0; i < rgba.size(); i += 4, j += 3)  // opaque RGB, as OpenCV writes it on Linux
          std::memmove(&rgba[j], &rgba[i], 3);
        stbi_write_png((frames_dir_ + name).c_str(), width_, height_, 3, rgba.data(), 3 * width_);
#else
        cv::Mat img(height_, width_, CV_8UC4, rgba.data()), bgr;
        cv::cvtColor(img, bgr, cv::COLOR_RGBA2BGR);
        cv::imwrite(frames_dir_ + name, bgr);
#endif
      }
      tp.pose.rotations.clear();
    }
  } catch (const std::exception& e) {
    error_ = e.what();
  }
}

OffscreenStats OffscreenLiveRender::finish() {
  queue_.close();
  if (thread_.joinable()) thread_.join();
  if (!error_.empty()) throw RuntimeError("render-offscreen: " + error_);
  OffscreenStats s;
  s.frames_drawn = drawn_.load();
  s.poses_skipped = static_cast<int64_t>(queue_.dropped());
  s.draw = draw_.summary();
  return s;
}

}  // namespace motus::cli
