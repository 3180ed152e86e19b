#include "runtime/render/video.h"

#include <sndfile.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <spdlog/spdlog.h>

#include "runtime/error.h"
#include "runtime/motion/clip.h"
#include "runtime/render/renderer.h"

extern char** environ;

namespace motus::render {
namespace fs = std::filesystem;

namespace {

std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (!path) return "";
  std::stringstream ss(path);
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    fs::path p = fs::path(dir.empty() ? "." : dir) / name;
    if (::access(p.c_str(), X_OK) == 0) return p.string();
  }
  return "";
}

// Runs a program without a shell (paths need no quoting); returns its exit status.
int run_program(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Copies the speech (from `offset_s`, any format libsndfile reads) to a 16-bit PCM WAV.
void write_wav_copy(const std::string& in_path, double offset_s, const std::string& out_path) {
  SF_INFO info{};
  SNDFILE* in = sf_open(in_path.c_str(), SFM_READ, &info);
  if (!in) throw InputError(in_path, std::string("cannot read audio: ") + sf_strerror(nullptr));
  SF_INFO out_info{};
  out_info.samplerate = info.samplerate;
  out_info.channels = info.channels;
  out_info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* out = sf_open(out_path.c_str(), SFM_WRITE, &out_info);
  if (!out) {
    sf_close(in);
    throw InputError(out_path, "cannot write the speech WAV");
  }
  if (offset_s > 0) sf_seek(in, static_cast<sf_count_t>(offset_s * info.samplerate), SEEK_SET);
  std::vector<float> buf(4096 * std::max(info.channels, 1));
  sf_count_t got;
  while ((got = sf_readf_float(in, buf.data(), 4096)) > 0) sf_writef_float(out, buf.data(), got);
  sf_close(out);
  sf_close(in);
}

}  // namespace

void parse_size(const std::string& text, int& width, int& height, const std::string& what) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w < 16 ||
      h < 16 || w > 8192 || h > 8192)
    throw InputError(what, "'" + text + "' is not a size like 1280x720 (16..8192 each)");
  width = w;
  height = h;
}

VideoResult render_clip_to_video(const MotionClip& clip, const VideoOptions& opt) {
  if (clip.frames() <= 0) throw InputError("clip", "has no frames to render");
  if (clip.rotations.size() != static_cast<size_t>(clip.frames()) * kCanonicalBones)
    throw InputError("clip", "rotation count does not match its frames");
  if (opt.out_video.empty() && opt.frames_dir.empty())
    throw InputError("render", "nothing to write: give an output video and/or a frames directory");
  if (!(clip.fps > 0 && clip.fps <= 1000)) throw InputError("clip", "has an invalid frame rate");
  if (opt.width % 2 || opt.height % 2)
    throw InputError("--size", "width and height must be even for MP4 video");
  if (!opt.audio_path.empty() && ::access(opt.audio_path.c_str(), R_OK) != 0)
    throw InputError(opt.audio_path, "cannot open the audio file");

  VideoResult res;
  if (!opt.frames_dir.empty()) {
    std::error_code ec;
    fs::create_directories(opt.frames_dir, ec);
    if (ec || !fs::is_directory(opt.frames_dir)) throw InputError(opt.frames_dir, "cannot create the frames directory");
  }
  const std::string ffmpeg = opt.audio_path.empty() || opt.out_video.empty() ? "" : find_on_path("ffmpeg");
  const std::string silent_path = ffmpeg.empty() ? opt.out_video : opt.out_video + ".silent.mp4";

  std::unique_ptr<GlContext> ctx = create_osmesa_context();
  Renderer renderer(*ctx, avatar_or_default(opt.avatar), opt.width, opt.height, opt.scene);

  cv::VideoWriter writer;
  if (!opt.out_video.empty()) {
    if (fs::path(opt.out_video).has_parent_path()) {
      std::error_code ec;
      fs::create_directories(fs::path(opt.out_video).parent_path(), ec);
    }
    const bool avi = fs::path(opt.out_video).extension() == ".avi";
    const int fourcc = avi ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G') : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    if (!writer.open(silent_path, cv::CAP_FFMPEG, fourcc, clip.fps, cv::Size(opt.width, opt.height), true))
      throw InputError(opt.out_video, "cannot write the video (OpenCV VideoWriter could not open it)");
  }

  std::vector<uint8_t> rgba;
  cv::Mat bgr(opt.height, opt.width, CV_8UC3), bgra;
  const std::vector<int> png_params = {cv::IMWRITE_PNG_COMPRESSION, 3};
  const double dt = 1.0 / clip.fps;
  const glm::vec4 bg = opt.scene.background;
  for (int f = 0; f < clip.frames(); ++f) {
    renderer.draw(clip.pose(f), f == 0 ? 0.0 : dt);
    renderer.read_rgba(rgba);
    cv::Mat view(opt.height, opt.width, CV_8UC4, rgba.data());
    if (!opt.frames_dir.empty()) {
      cv::cvtColor(view, bgra, cv::COLOR_RGBA2BGRA);
      char name[32];
      std::snprintf(name, sizeof name, "frame_%06d.png", f);
      const std::string p = (fs::path(opt.frames_dir) / name).string();
      if (!cv::imwrite(p, bgra, png_params)) throw InputError(p, "cannot write the PNG frame");
    }
    if (writer.isOpened()) {
      if (opt.scene.transparent) {
        // Video has no alpha: composite over the background colour.
        for (int i = 0; i < opt.width * opt.height; ++i) {
          uint8_t* p = &rgba[4 * i];
          const float a = p[3] / 255.0f;
          for (int c = 0; c < 3; ++c) p[c] = static_cast<uint8_t>(p[c] * a + 255.0f * bg[c] * (1 - a) + 0.5f);
        }
      }
      cv::cvtColor(view, bgr, cv::COLOR_RGBA2BGR);
      writer.write(bgr);
    }
    res.frames = f + 1;
    if (opt.progress && !opt.progress(res.frames, clip.frames())) break;
  }
  writer.release();

  if (!opt.out_video.empty()) {
    res.video_path = opt.out_video;
    if (!opt.audio_path.empty()) {
      if (!ffmpeg.empty()) {
        char offset[32];
        std::snprintf(offset, sizeof offset, "%.3f", opt.audio_offset_s);
        const int rc = run_program({ffmpeg, "-y", "-loglevel", "error", "-i", silent_path, "-ss", offset, "-i",
                                    opt.audio_path, "-map", "0:v:0", "-map", "1:a:0", "-c:v", "copy", "-c:a",
                                    "aac", "-shortest", opt.out_video});
        if (rc == 0) {
          res.audio_muxed = true;
          fs::remove(silent_path);
        } else {
          spdlog::warn("ffmpeg could not mux the speech (exit {}); keeping the silent video", rc);
          fs::rename(silent_path, opt.out_video);
        }
      }
      if (!res.audio_muxed) {
        res.wav_path = fs::path(opt.out_video).replace_extension(".wav").string();
        write_wav_copy(opt.audio_path, opt.audio_offset_s, res.wav_path);
        spdlog::info("{}: video is silent ({}); speech written beside it to {}", opt.out_video,
                     ffmpeg.empty() ? "no ffmpeg binary on PATH" : "ffmpeg failed", res.wav_path);
      }
    }
  }
  return res;
}

}  // namespace motus::render

namespace motus::render {

void parse_background(const std::string& text, SceneOptions& scene) {
  if (text == "transparent") {
    scene.transparent = true;
    return;
  }
  unsigned r = 0, g = 0, b = 0;
  float fr, fg, fb;
  char extra;
  if (text.size() == 7 && std::sscanf(text.c_str(), "#%2x%2x%2x%c", &r, &g, &b, &extra) == 3) {
    scene.background = {r / 255.0f, g / 255.0f, b / 255.0f, 1.0f};
  } else if (std::sscanf(text.c_str(), "%f,%f,%f%c", &fr, &fg, &fb, &extra) == 3 && fr >= 0 && fr <= 1 && fg >= 0 &&
             fg <= 1 && fb >= 0 && fb <= 1) {
    scene.background = {fr, fg, fb, 1.0f};
  } else {
    throw InputError("--background", "'" + text + "' is not 'transparent', '#rrggbb' or 'r,g,b' (0..1)");
  }
  scene.transparent = false;
}

}  // namespace motus::render
