#include "video_cli.h"

#include "checks.h"
#include "runtime/error.h"

namespace motus::cli {

void add_video_options(CLI::App& app, VideoArgs& a) {
  app.add_option("--out-video", a.out_video, "MP4 (or .avi) of the avatar: H.264 with the speech when ffmpeg exists");
  app.add_option("--frames-dir", a.frames_dir, "Directory for numbered PNG frames (frame_000000.png ...)");
  app.add_option("--avatar", a.avatar, "VRM 0.x/1.0 or humanoid glTF/GLB avatar (default: built-in)");
  app.add_option("--size", a.size, "Frame size WxH")->capture_default_str();
  app.add_option("--background", a.background, "'transparent' (PNG alpha), '#rrggbb' or 'r,g,b'");
  app.add_option("--msaa", a.msaa, "Multisamples per pixel (1 = off)")->capture_default_str();
  app.add_option("--camera", a.camera, "Shot: upper (hips to the top of the head) or full (the whole body); it follows the avatar")
      ->check(CLI::IsMember({"upper", "full"}))
      ->capture_default_str();
}

void check_video_outputs(const VideoArgs& a) {
  check_output_file(a.out_video, "--out-video");
  check_output_dir(a.frames_dir, "--frames-dir");
  check_int_range(a.msaa, 1, 16, "--msaa");
  if (!a.avatar.empty()) check_input_file(a.avatar, "avatar file");
}

render::VideoOptions video_options(const VideoArgs& a, const std::string& audio_path) {
  render::VideoOptions v;
  v.out_video = a.out_video;
  v.frames_dir = a.frames_dir;
  v.avatar = a.avatar;
  v.audio_path = audio_path;
  render::parse_size(a.size, v.width, v.height);
  if (!a.background.empty()) render::parse_background(a.background, v.scene);
  v.scene.msaa = a.msaa;
  v.scene.shot = a.camera == "full" ? render::SceneOptions::Shot::Full : render::SceneOptions::Shot::Upper;
  if (!a.out_video.empty() && (v.width % 2 || v.height % 2))
    throw InputError("--size", "'" + a.size + "': width and height must be even for MP4 video");
  return v;
}

}  // namespace motus::cli
