// `motus play X.bvh --out-video Y.mp4`: renders any BVH (retargeted onto the canonical skeleton)
// on the default avatar or a VRM, headless, to an MP4 and/or numbered PNG frames, with a face
// that blinks and, given the speech, talks.
#include "checks.h"
#include "cli.h"

#include <algorithm>
#include <cstdio>
#include <vector>

#include "runtime/motion/bvh.h"
#include "runtime/motion/clip_resample.h"
#include "runtime/render/video.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/face_animator.h"
#include "runtime/stream/features.h"
#include "runtime/stream/lipsync.h"
#include "progress.h"
#include "video_cli.h"

namespace {

struct Params {
  std::string bvh, audio;
  motus::cli::VideoArgs video;
  double fps = 30.0;
  double start = 0.0, duration = -1.0;
};

int run(const Params& p) {
  motus::cli::check_video_outputs(p.video);
  if (!p.audio.empty()) motus::cli::check_input_file(p.audio, "audio file");
  motus::cli::check_range(p.fps, 1, 240, "--fps");
  motus::cli::check_range(p.start, 0, 1e7, "--start");
  if (p.duration != -1.0) motus::cli::check_range(p.duration, 0.001, 1e7, "--duration");
  motus::render::VideoOptions opt = motus::cli::video_options(p.video, p.audio);
  motus::MotionClip clip = motus::resample_clip(motus::read_bvh(p.bvh), p.fps);
  const int first = std::min(clip.frames(), static_cast<int>(p.start * clip.fps + 0.5));
  const int count = p.duration < 0 ? clip.frames() - first
                                   : std::min(clip.frames() - first, static_cast<int>(p.duration * clip.fps + 0.5));
  if (first > 0 || count < clip.frames()) {
    motus::MotionClip cut = clip;
    cut.resize(count);
    for (int f = 0; f < count; ++f) cut.set_pose(f, clip.pose(first + f));
    clip = std::move(cut);
  }
  opt.audio_offset_s = p.start;
  // The face: blinks always, and with --audio the lips follow the speech (the runtime's lip sync
  // over the same stretch of audio the video carries).
  std::vector<motus::MouthState> lips;
  if (!p.audio.empty()) {
    std::vector<float> pcm;
    auto source = motus::open_audio_file(p.audio, motus::kAudioRate);
    motus::AudioChunk chunk;
    while (source->read(chunk)) pcm.insert(pcm.end(), chunk.samples.begin(), chunk.samples.end());
    const size_t skip = std::min(pcm.size(), static_cast<size_t>(p.start * motus::kAudioRate));
    lips = motus::mouth_track(pcm.data() + skip, pcm.size() - skip, motus::frame_count(static_cast<int64_t>(pcm.size() - skip)));
  }
  std::vector<motus::FaceWeights> faces(static_cast<size_t>(clip.frames()));
  motus::FaceAnimator face;
  for (int f = 0; f < clip.frames(); ++f) {
    const double t = f / clip.fps;
    const size_t k = static_cast<size_t>(t * motus::kFeatureFps + 0.5);
    const motus::Pose pose = clip.pose(f);  // the eyes keep their look as the head moves
    faces[f] = face.face(t, k < lips.size() ? lips[k] : motus::MouthState{}, "", &pose);
  }
  opt.faces = faces;
  motus::cli::ProgressLine progress("play: video", clip.frames(), "frames");
  opt.progress = [&progress](int64_t done, int64_t) {
    progress.update(static_cast<double>(done));
    return true;
  };
  const auto res = motus::render::render_clip_to_video(clip, opt);
  progress.finish();
  if (!res.video_path.empty())
    std::printf("%s: %lld frames at %.0f fps%s\n", res.video_path.c_str(), static_cast<long long>(res.frames), clip.fps,
                res.audio_muxed ? ", speech muxed" : res.wav_path.empty() ? "" : (", speech in " + res.wav_path).c_str());
  if (!p.video.frames_dir.empty()) std::printf("%s: %lld PNG frames\n", p.video.frames_dir.c_str(), static_cast<long long>(res.frames));
  return motus::cli::kOk;
}

motus::cli::Command play_cmd("play", [](CLI::App& app) {
  auto p = std::make_shared<Params>();
  app.description("Render a BVH on an avatar to an MP4 and/or PNG frames (headless)");
  app.add_option("bvh", p->bvh, "Motion to render (any BVH; retargeted to the canonical skeleton)")->required();
  motus::cli::add_video_options(app, p->video);
  app.add_option("--audio", p->audio, "Speech to put in the video (muxed with ffmpeg, else a WAV beside it)");
  app.add_option("--fps", p->fps, "Video frame rate (the motion is resampled)")->capture_default_str();
  app.add_option("--start", p->start, "Start time in the BVH, seconds")->capture_default_str();
  app.add_option("--duration", p->duration, "Seconds to render (default: to the end)");
  return [p]() {
    if (!p->video.wanted()) throw motus::cli::UsageError("nothing to write: give --out-video and/or --frames-dir");
    return run(*p);
  };
});

}  // namespace
