// Video output: numbered PNG frames in render order, an MP4 that OpenCV reads back with the
// right frame count and rate, and the speech either muxed (ffmpeg present) or beside it.
#include <gtest/gtest.h>
#include <sndfile.h>
#include <unistd.h>

#include <filesystem>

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

TEST(RenderVideo, BadRequestsFailClearly) {
  VideoOptions o;
  EXPECT_THROW(render_clip_to_video(wave_clip(2), o), InputError);  // nothing to write
  o.out_video = "/proc/definitely/not/writable.mp4";
  EXPECT_THROW(render_clip_to_video(MotionClip{}, o), InputError);  // no frames
  o.out_video = (fs::temp_directory_path() / "x.mp4").string();
  o.audio_path = "/nonexistent/speech.wav";
  EXPECT_THROW(render_clip_to_video(wave_clip(2), o), InputError);
  int w, h;
  EXPECT_THROW(parse_size("1280by720", w, h), InputError);
  EXPECT_THROW(parse_size("1x1", w, h), InputError);
  parse_size("640x360", w, h);
  EXPECT_EQ(w, 640);
  EXPECT_EQ(h, 360);
}
