// Video output: numbered PNG frames in render order, an MP4 that OpenCV reads back with the
// right frame count and rate, and the speech either muxed (ffmpeg present) or beside it.
#include <gtest/gtest.h>
#include <sndfile.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "runtime/error.h"
#include "runtime/motion/clip.h"
#include "runtime/render/avatar_pose.h"
#include "runtime/render/video.h"
#include "tests/render/render_fixture.h"

using namespace motus;
using namespace motus::render;
namespace fs = std::filesystem;

namespace {

MotionClip wave_clip(int frames) {
  MotionClip c;
  c.fps = 30;
  c.resize(frames);
  for (int f = 0; f < frames; ++f) {
    Pose p = rtest::pose_with("RightUpperArm", {0, 0, 1}, 10.0f * f, rest_pose());
    c.set_pose(f, p);
  }
  return c;
}

std::string write_tone(const fs::path& path, double seconds) {
  SF_INFO info{};
  info.samplerate = 16000;
  info.channels = 1;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  std::vector<float> x(static_cast<size_t>(seconds * 16000));
  for (size_t i = 0; i < x.size(); ++i) x[i] = 0.2f * std::sin(2 * 3.14159f * 220 * i / 16000.0f);
  sf_writef_float(f, x.data(), static_cast<sf_count_t>(x.size()));
  sf_close(f);
  return path.string();
}

}  // namespace

TEST(RenderVideo, FramesAndMp4) {
  const fs::path dir = fs::temp_directory_path() / ("motus_test_video_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  VideoOptions o;
  o.out_video = (dir / "out.mp4").string();
  o.frames_dir = (dir / "frames").string();
  o.width = 160;
  o.height = 96;
  o.audio_path = write_tone((fs::create_directories(dir), dir / "speech.wav"), 0.5);
  const VideoResult res = render_clip_to_video(wave_clip(12), o);
  EXPECT_EQ(res.frames, 12);
  for (int f = 0; f < 12; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06d.png", f);
    const cv::Mat img = cv::imread((dir / "frames" / name).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(img.empty()) << name;
    EXPECT_EQ(img.cols, 160);
    EXPECT_EQ(img.rows, 96);
  }
  // Render order: the arm rises over the clip, so the first and last frames differ.
  const cv::Mat a = cv::imread((dir / "frames/frame_000000.png").string()), b = cv::imread((dir / "frames/frame_000011.png").string());
  EXPECT_GT(cv::norm(a, b, cv::NORM_L1), 1000.0);
  cv::VideoCapture cap(o.out_video);
  ASSERT_TRUE(cap.isOpened());
  EXPECT_NEAR(cap.get(cv::CAP_PROP_FPS), 30.0, 0.01);
  int n = 0;
  cv::Mat frame;
  while (cap.read(frame)) ++n;
  EXPECT_EQ(n, 12);
  if (res.audio_muxed) {
    EXPECT_TRUE(res.wav_path.empty());
  } else {
    ASSERT_FALSE(res.wav_path.empty());
    SF_INFO info{};
    SNDFILE* f = sf_open(res.wav_path.c_str(), SFM_READ, &info);
    ASSERT_NE(f, nullptr) << res.wav_path;
    EXPECT_EQ(info.frames, 8000);
    sf_close(f);
  }
  fs::remove_all(dir);
}

namespace {
// Runs `body` with PATH set to `dir` only (which programs render_clip_to_video finds).
template <class F>
void with_path(const fs::path& dir, F body) {
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  ::setenv("PATH", dir.c_str(), 1);
  try {
    body();
  } catch (...) {
    ::setenv("PATH", saved.c_str(), 1);
    throw;
  }
  ::setenv("PATH", saved.c_str(), 1);
}
}  // namespace

TEST(RenderVideo, WithFfmpegTheMp4IsH264WithTheSpeechIn) {
  if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0) GTEST_SKIP() << "no ffmpeg program on PATH";
  const fs::path dir = fs::temp_directory_path() / ("motus_test_h264_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  VideoOptions o;
  o.out_video = (dir / "out.mp4").string();
  o.width = 160;
  o.height = 96;
  o.audio_path = write_tone(dir / "speech.wav", 0.5);
  const VideoResult res = render_clip_to_video(wave_clip(15), o);
  EXPECT_TRUE(res.audio_muxed);
  EXPECT_TRUE(res.wav_path.empty());
  EXPECT_TRUE(res.codec == "h264" || res.codec == "mpeg4") << res.codec;
  // What the file says, from ffprobe: the video codec, then the audio stream.
  const std::string probe = "ffprobe -v error -show_entries stream=codec_name -of csv=p=0 '" + o.out_video + "' > '" +
                            (dir / "probe.txt").string() + "'";
  ASSERT_EQ(std::system(probe.c_str()), 0);
  std::ifstream in(dir / "probe.txt");
  std::string video_codec, audio_codec;
  std::getline(in, video_codec);
  std::getline(in, audio_codec);
  EXPECT_EQ(video_codec, res.codec);
  EXPECT_EQ(audio_codec, "aac");
  fs::remove_all(dir);
}

TEST(RenderVideo, WithoutFfmpegTheSpeechGoesBesideTheVideo) {
  const fs::path dir = fs::temp_directory_path() / ("motus_test_noffmpeg_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "empty");
  VideoOptions o;
  o.out_video = (dir / "out.mp4").string();
  o.width = 160;
  o.height = 96;
  o.audio_path = write_tone(dir / "speech.wav", 0.5);
  VideoResult res;
  with_path(dir / "empty", [&] { res = render_clip_to_video(wave_clip(6), o); });
  EXPECT_FALSE(res.audio_muxed);
  EXPECT_EQ(res.codec, "mpeg4");
  EXPECT_TRUE(fs::exists(res.wav_path)) << res.wav_path;
  cv::VideoCapture cap(o.out_video);
  EXPECT_TRUE(cap.isOpened());
  fs::remove_all(dir);
}

TEST(RenderVideo, AnFfmpegThatDiesIsAnErrorNotACrash) {
  // A broken ffmpeg (it exits at once): the pipe closes under the writer. That must be an error
  // naming the video, not SIGPIPE taking the process down.
  const fs::path dir = fs::temp_directory_path() / ("motus_test_badffmpeg_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "bin");
  {
    std::ofstream f(dir / "bin" / "ffmpeg");
    f << "#!/bin/sh\nexit 3\n";
  }
  fs::permissions(dir / "bin" / "ffmpeg", fs::perms::owner_all);
  VideoOptions o;
  o.out_video = (dir / "out.mp4").string();
  o.width = 320;
  o.height = 240;
  try {
    with_path(dir / "bin", [&] { render_clip_to_video(wave_clip(30), o); });
    ADD_FAILURE() << "no error from a dead ffmpeg";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("ffmpeg"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("out.mp4"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(RenderVideo, BadRequestsFailClearly) {
  VideoOptions o;
  EXPECT_THROW(render_clip_to_video(wave_clip(2), o), InputError);  // nothing to write
  o.out_video = "/proc/definitely/not/writable.mp4";
  EXPECT_THROW(render_clip_to_video(MotionClip{}, o), InputError);  // no frames
  o.out_video = (fs::temp_directory_path() / "x.mp4").string();
  o.audio_path = "/nonexistent/speech.wav";
  EXPECT_THROW(render_clip_to_video(wave_clip(2), o), InputError);
  int w, h;
  EXPECT_THROW(parse_size("1280by720", w, h), ArgumentError);
  EXPECT_THROW(parse_size("1x1", w, h), ArgumentError);
  parse_size("640x360", w, h);
  EXPECT_EQ(w, 640);
  EXPECT_EQ(h, 360);
}
