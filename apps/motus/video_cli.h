// Video output options shared by `motus play` and `motus render`: where to write (MP4 / PNG
// frames), which avatar, frame size, background and multisampling.
#pragma once
#include <CLI/CLI.hpp>
#include <string>

#include "runtime/render/video.h"

namespace motus::cli {

struct VideoArgs {
  std::string out_video, frames_dir, avatar, size = "1280x720", background, camera = "upper";
  int msaa = 4;  // the video default

  bool wanted() const { return !out_video.empty() || !frames_dir.empty(); }
};

// --out-video, --frames-dir, --avatar, --size, --background, --msaa, --camera.
void add_video_options(CLI::App& app, VideoArgs& a);
// The output paths, --msaa and the avatar file, checked before any work (checks.h).
void check_video_outputs(const VideoArgs& a);
// Parsed into render options (throws InputError for a bad size or background); audio_path is the
// speech to mux into the MP4, or empty.
render::VideoOptions video_options(const VideoArgs& a, const std::string& audio_path);

}  // namespace motus::cli
