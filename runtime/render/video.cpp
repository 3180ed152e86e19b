#include "runtime/render/video.h"

#include <sndfile.h>
#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#include <io.h>
#else
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#endif

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#ifdef _WIN32
#include <stb_image_write.h>  // the implementation is compiled with tinygltf's (cmake/windows_deps.cmake)
#else
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#endif
#include "runtime/logger.h"

#include "runtime/error.h"
#include "runtime/motion/clip.h"
#include "runtime/render/renderer.h"

#ifndef _WIN32
extern char** environ;
#endif

namespace motus::render {
namespace fs = std::filesystem;

namespace {

#ifdef _WIN32
// Windows: ffmpeg.exe beside motus.exe first (the zip's README suggests putting it there), then PATH.
std::string find_on_path(const std::string& name) {
  const std::string exe = name + ".exe";
  std::wstring self(32768, L'\0');
  const DWORD n = GetModuleFileNameW(nullptr, self.data(), static_cast<DWORD>(self.size()));
  std::error_code ec;
  if (n > 0 && n < self.size()) {
    self.resize(n);
    const fs::path beside = fs::path(self).parent_path() / exe;
    if (fs::is_regular_file(beside, ec)) return beside.string();
  }
  const char* path = std::getenv("PATH");
  if (!path) return "";
  std::stringstream ss(path);
  std::string dir;
  while (std::getline(ss, dir, ';')) {
    if (dir.empty()) continue;
    const fs::path p = fs::path(dir) / exe;
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

// One argument as the C runtime's command-line parser reads it back (quotes, backslashes).
std::wstring quote_arg(const std::string& arg) {
  const std::wstring a = fs::path(arg).wstring();
  if (!a.empty() && a.find_first_of(L" \t\"") == std::wstring::npos) return a;
  std::wstring out = L"\"";
  size_t slashes = 0;
  for (wchar_t c : a) {
    if (c == L'\\') {
      ++slashes;
      continue;
    }
    out.append(c == L'"' ? 2 * slashes + 1 : slashes, L'\\');
    slashes = 0;
    out.push_back(c);
  }
  out.append(2 * slashes, L'\\');
  return out + L"\"";
}

// Starts args[0] with `stdin_read` (or nothing) as its standard input; false when it cannot start.
bool spawn(const std::vector<std::string>& args, HANDLE stdin_read, PROCESS_INFORMATION& pi) {
  std::wstring cmd;
  for (const auto& a : args) cmd += (cmd.empty() ? L"" : L" ") + quote_arg(a);
  STARTUPINFOW si{};
  si.cb = sizeof si;
  si.dwFlags = STARTF_USESTDHANDLES;
  si.hStdInput = stdin_read ? stdin_read : GetStdHandle(STD_INPUT_HANDLE);
  si.hStdOutput = GetStdHandle(STD_OUTPUT_HANDLE);
  si.hStdError = GetStdHandle(STD_ERROR_HANDLE);
  const std::wstring app = fs::path(args[0]).wstring();
  return CreateProcessW(app.c_str(), cmd.data(), nullptr, nullptr, TRUE, 0, nullptr, nullptr, &si, &pi) != 0;
}

int wait_exit(PROCESS_INFORMATION& pi) {
  WaitForSingleObject(pi.hProcess, INFINITE);
  DWORD code = static_cast<DWORD>(-1);
  GetExitCodeProcess(pi.hProcess, &code);
  CloseHandle(pi.hProcess);
  CloseHandle(pi.hThread);
  return static_cast<int>(code);
}

int run_program(const std::vector<std::string>& args) {
  PROCESS_INFORMATION pi{};
  if (!spawn(args, nullptr, pi)) return -1;
  return wait_exit(pi);
}

// ffmpeg.exe fed raw RGBA frames through an anonymous pipe on its stdin.
class FfmpegEncoder {
 public:
  explicit FfmpegEncoder(const std::vector<std::string>& args) {
    SECURITY_ATTRIBUTES sa{sizeof sa, nullptr, TRUE};
    HANDLE rd = nullptr;
    if (!CreatePipe(&rd, &wr_, &sa, 1 << 20)) throw RuntimeError("video: cannot create a pipe to ffmpeg");
    SetHandleInformation(wr_, HANDLE_FLAG_INHERIT, 0);  // only the read end goes to ffmpeg
    const bool ok = spawn(args, rd, pi_);
    CloseHandle(rd);
    if (!ok) {
      CloseHandle(wr_);
      wr_ = nullptr;
      throw RuntimeError("video: cannot start " + args[0]);
    }
    running_ = true;
  }
  ~FfmpegEncoder() { finish(); }
  FfmpegEncoder(const FfmpegEncoder&) = delete;
  FfmpegEncoder& operator=(const FfmpegEncoder&) = delete;
  bool write(const uint8_t* data, size_t n) {
    if (!wr_) return false;
    while (n > 0) {
      DWORD k = 0;
      if (!WriteFile(wr_, data, static_cast<DWORD>(std::min<size_t>(n, 1 << 24)), &k, nullptr) || k == 0) return false;
      data += k;
      n -= k;
    }
    return true;
  }
  int finish() {
    if (wr_) {
      CloseHandle(wr_);
      wr_ = nullptr;
    }
    if (!running_) return status_;
    status_ = wait_exit(pi_);
    running_ = false;
    return status_;
  }

 private:
  HANDLE wr_ = nullptr;
  PROCESS_INFORMATION pi_{};
  bool running_ = false;
  int status_ = -1;
};
#else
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

// An ffmpeg process fed raw RGBA frames on its stdin: it encodes (H.264 where it can) and muxes
// the speech in one pass, on its own core, while the renderer draws the next frame.
class FfmpegEncoder {
 public:
  explicit FfmpegEncoder(const std::vector<std::string>& args) {
    int fds[2];
    if (::pipe(fds) != 0) throw RuntimeError("video: cannot create a pipe to ffmpeg");
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fds[0], 0);
    posix_spawn_file_actions_addclose(&fa, fds[1]);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const int rc = posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    ::close(fds[0]);
    if (rc != 0) {
      ::close(fds[1]);
      throw RuntimeError("video: cannot start " + args[0]);
    }
    fd_ = fds[1];
  }
  ~FfmpegEncoder() { finish(); }
  FfmpegEncoder(const FfmpegEncoder&) = delete;
  FfmpegEncoder& operator=(const FfmpegEncoder&) = delete;
  // False once ffmpeg has gone away (it said why on stderr). A closed pipe must not kill the
  // process: SIGPIPE is blocked on this thread for the write and a pending one is consumed.
  bool write(const uint8_t* data, size_t n) {
    if (fd_ < 0) return false;
    sigset_t pipe_set, old;
    sigemptyset(&pipe_set);
    sigaddset(&pipe_set, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe_set, &old);
    bool ok = true;
    while (n > 0) {
      const ssize_t k = ::write(fd_, data, n);
      if (k < 0 && errno == EINTR) continue;
      if (k <= 0) {
        ok = false;
        break;
      }
      data += k;
      n -= static_cast<size_t>(k);
    }
    if (!ok) {
      const timespec zero{0, 0};
      sigtimedwait(&pipe_set, nullptr, &zero);
    }
    pthread_sigmask(SIG_SETMASK, &old, nullptr);
    return ok;
  }
  // Closes its input and waits; returns ffmpeg's exit status (-1: it did not exit normally).
  int finish() {
    if (fd_ >= 0) {
      ::close(fd_);
      fd_ = -1;
    }
    if (pid_ <= 0) return status_;
    int st = 0;
    status_ = waitpid(pid_, &st, 0) < 0 ? -1 : (WIFEXITED(st) ? WEXITSTATUS(st) : -1);
    pid_ = -1;
    return status_;
  }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  int status_ = -1;
};
#endif

// Whether this ffmpeg has libx264 (Debian's does): one tiny encode, ~0.1 s.
bool ffmpeg_has_x264(const std::string& ffmpeg) {
  return run_program({ffmpeg, "-hide_banner", "-loglevel", "quiet", "-f", "lavfi", "-i", "color=s=64x64:d=0.1", "-c:v",
                      "libx264", "-f", "null", "-"}) == 0;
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
    throw ArgumentError(what, ": '" + text + "' is not a size like 1280x720 (16..8192 each)");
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
    throw ArgumentError("size", ": width and height must be even for MP4 video");
  if (!opt.audio_path.empty() && ::access(opt.audio_path.c_str(), R_OK) != 0)
    throw InputError(opt.audio_path, "cannot open the audio file");

  VideoResult res;
  if (!opt.frames_dir.empty()) {
    std::error_code ec;
    fs::create_directories(opt.frames_dir, ec);
    if (ec || !fs::is_directory(opt.frames_dir)) throw InputError(opt.frames_dir, "cannot create the frames directory");
  }
  // MP4 goes through the ffmpeg program when there is one (H.264 and the speech as AAC, in one
  // pass, encoded on another core); without it, OpenCV writes MPEG-4 Part 2 and the speech goes
  // beside it as a WAV. AVI is always OpenCV's Motion JPEG.
  const bool avi = !opt.out_video.empty() && fs::path(opt.out_video).extension() == ".avi";
  const std::string ffmpeg = opt.out_video.empty() || avi ? "" : find_on_path("ffmpeg");

  std::unique_ptr<GlContext> ctx = create_osmesa_context();
  Renderer renderer(*ctx, avatar_or_default(opt.avatar), opt.width, opt.height, opt.scene);

  if (!opt.out_video.empty() && fs::path(opt.out_video).has_parent_path()) {
    std::error_code ec;
    fs::create_directories(fs::path(opt.out_video).parent_path(), ec);
  }
  std::unique_ptr<FfmpegEncoder> encoder;
#ifdef _WIN32
  // No OpenCV on Windows: video needs ffmpeg.exe. Checked before the first frame is drawn.
  if (ffmpeg.empty() && !opt.out_video.empty())
    throw ArgumentError("frames_dir", " writes PNG frames without it",
                        opt.out_video + ": writing video needs ffmpeg.exe beside motus.exe or on PATH (the Windows "
                                        "build has no encoder of its own); ");
  struct NoWriter {
    bool isOpened() const { return false; }
    void release() {}
  } writer;
#else
  cv::VideoWriter writer;
#endif
  if (!ffmpeg.empty()) {
    res.codec = ffmpeg_has_x264(ffmpeg) ? "h264" : "mpeg4";
    char size[32], fps[32], offset[32];
    std::snprintf(size, sizeof size, "%dx%d", opt.width, opt.height);
    std::snprintf(fps, sizeof fps, "%.6f", clip.fps);
    std::snprintf(offset, sizeof offset, "%.3f", opt.audio_offset_s);
    std::vector<std::string> args = {ffmpeg, "-y", "-hide_banner", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt",
                                     "rgba", "-s", size, "-framerate", fps, "-i", "pipe:0"};
    if (!opt.audio_path.empty())
      args.insert(args.end(), {"-ss", offset, "-i", opt.audio_path, "-map", "0:v:0", "-map", "1:a:0"});
    if (res.codec == "h264")
      args.insert(args.end(), {"-c:v", "libx264", "-preset", "veryfast", "-crf", "20"});
    else
      args.insert(args.end(), {"-c:v", "mpeg4", "-q:v", "3"});
    args.insert(args.end(), {"-pix_fmt", "yuv420p", "-movflags", "+faststart"});
    if (!opt.audio_path.empty()) args.insert(args.end(), {"-c:a", "aac", "-shortest"});
    args.push_back(opt.out_video);
    encoder = std::make_unique<FfmpegEncoder>(args);
  }
#ifndef _WIN32
  else if (!opt.out_video.empty()) {
    res.codec = avi ? "mjpeg" : "mpeg4";
    const int fourcc = avi ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G') : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
    if (!writer.open(opt.out_video, cv::CAP_FFMPEG, fourcc, clip.fps, cv::Size(opt.width, opt.height), true))
      throw InputError(opt.out_video, "cannot write the video (OpenCV VideoWriter could not open it)");
  }
#endif

  std::vector<uint8_t> rgba;
#ifdef _WIN32
  stbi_write_png_compression_level = 3;
#else
  cv::Mat bgr(opt.height, opt.width, CV_8UC3), bgra;
  const std::vector<int> png_params = {cv::IMWRITE_PNG_COMPRESSION, 3};
#endif
  const double dt = 1.0 / clip.fps;
  const glm::vec4 bg = opt.scene.background;
  for (int f = 0; f < clip.frames(); ++f) {
    renderer.draw(clip.pose(f), f == 0 ? 0.0 : dt,
                  static_cast<size_t>(f) < opt.faces.size() ? opt.faces[f] : FaceWeights{});
    renderer.read_rgba(rgba);
#ifndef _WIN32
    cv::Mat view(opt.height, opt.width, CV_8UC4, rgba.data());
#endif
    if (!opt.frames_dir.empty()) {
      char name[32];
      std::snprintf(name, sizeof name, "frame_%06d.png", f);
      const std::string p = (fs::path(opt.frames_dir) / name).string();
#ifdef _WIN32
      if (!stbi_write_png(p.c_str(), opt.width, opt.height, 4, rgba.data(), 4 * opt.width))
        throw InputError(p, "cannot write the PNG frame");
#else
      cv::cvtColor(view, bgra, cv::COLOR_RGBA2BGRA);
      if (!cv::imwrite(p, bgra, png_params)) throw InputError(p, "cannot write the PNG frame");
#endif
    }
    if (encoder || writer.isOpened()) {
      if (opt.scene.transparent) {
        // Video has no alpha: composite over the background colour.
        for (int i = 0; i < opt.width * opt.height; ++i) {
          uint8_t* p = &rgba[4 * i];
          const float a = p[3] / 255.0f;
          for (int c = 0; c < 3; ++c) p[c] = static_cast<uint8_t>(p[c] * a + 255.0f * bg[c] * (1 - a) + 0.5f);
        }
      }
      if (encoder) {
        if (!encoder->write(rgba.data(), rgba.size()))
          throw RuntimeError(opt.out_video + ": ffmpeg stopped taking frames (its message is above)");
      }
#ifndef _WIN32
      else {
        cv::cvtColor(view, bgr, cv::COLOR_RGBA2BGR);
        writer.write(bgr);
      }
#endif
    }
    res.frames = f + 1;
    if (opt.progress && !opt.progress(res.frames, clip.frames())) break;
  }
  writer.release();

  if (!opt.out_video.empty()) {
    res.video_path = opt.out_video;
    if (encoder) {
      const int rc = encoder->finish();
      if (rc != 0) throw RuntimeError(opt.out_video + ": ffmpeg failed (exit " + std::to_string(rc) + ")");
      res.audio_muxed = !opt.audio_path.empty();
    } else if (!opt.audio_path.empty()) {
      res.wav_path = fs::path(opt.out_video).replace_extension(".wav").string();
      write_wav_copy(opt.audio_path, opt.audio_offset_s, res.wav_path);
      logger().info("{}: video is silent ({}); speech written beside it to {}", opt.out_video,
                   avi ? "AVI output" : "no ffmpeg program on PATH: scripts/setup runtime installs it", res.wav_path);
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
    throw ArgumentError("background", ": '" + text + "' is not 'transparent', '#rrggbb' or 'r,g,b' (0..1)");
  }
  scene.transparent = false;
}

}  // namespace motus::render
