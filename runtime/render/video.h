// Rendering a motion clip of the canonical skeleton to files: numbered PNG frames and/or an
// MP4 (OpenCV VideoWriter, 30 fps or the clip's rate), with the speech muxed in when an
// `ffmpeg` binary is on PATH (otherwise the speech is written as a WAV beside the video and
// a log line says so). Headless: uses the OSMesa back end, no display needed.
#pragma once
#include <cstdint>
#include <functional>
#include <span>
#include <string>

#include "runtime/motion/face_weights.h"
#include "runtime/render/render_options.h"

namespace motus {
struct MotionClip;
}

namespace motus::render {

inline SceneOptions video_scene() {
  SceneOptions s;
  s.msaa = 4;
  return s;
}

struct VideoOptions {
  std::string out_video;   // .mp4 (or .avi); empty = no video
  std::string frames_dir;  // numbered PNGs frame_000000.png ... in render order; empty = none
  std::string avatar;      // .vrm / .glb / .gltf; empty = the built-in default avatar
  int width = 1280;
  int height = 720;
  std::span<const FaceWeights> faces;  // the face per frame (lip sync, blinks); empty = neutral
  std::string audio_path;  // speech to mux into the video; empty = silent video
  double audio_offset_s = 0.0;  // audio time of the clip's frame 0
  SceneOptions scene = video_scene();  // background, ground, camera framing (4x MSAA)
  // Called after each frame with (frames done, total); return false to stop early.
  std::function<bool(int64_t, int64_t)> progress;
};

struct VideoResult {
  int64_t frames = 0;
  std::string video_path;  // what was written ("" when none)
  std::string wav_path;    // the speech beside the video when it could not be muxed
  bool audio_muxed = false;
  std::string codec;       // "h264" (ffmpeg with libx264), "mpeg4", "mjpeg" (.avi); "" = no video
};

// Throws InputError (bad avatar / audio file, unwritable output) or RuntimeError (no GL).
VideoResult render_clip_to_video(const MotionClip& clip, const VideoOptions& options);

// Parses a background: "transparent", "#rrggbb" or "r,g,b" in 0..1 (throws InputError).
void parse_background(const std::string& text, SceneOptions& scene);

// Parses "1280x720" (throws InputError naming `what` on anything else).
void parse_size(const std::string& text, int& width, int& height, const std::string& what = "size");

}  // namespace motus::render
