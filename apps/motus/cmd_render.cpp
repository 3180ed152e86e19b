// `motus render`: speech file in, motion out (BVH, and video through the renderer), offline:
// 300-frame windows, stride 270, 30-frame cross-fades, batched. With --avatar the video shows
// the motion retargeted onto that avatar's rest pose and proportions (Ceres solver), as
// `motus live --avatar` does; the BVH stays on the canonical skeleton.
#include <cstdio>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "cli.h"
#include "runtime/error.h"
#include "runtime/motion/bvh.h"
#include "runtime/model/model.h"
#include "runtime/motion/retarget_solver.h"
#include "runtime/render/avatar.h"
#include "runtime/render/avatar_retarget.h"
#include "runtime/render/video.h"
#include "runtime/stream/audio_source.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "stream_cli.h"

namespace {

// Streams poses straight into a BVH file (motus::BvhStreamWriter): nothing accumulates, so a
// BVH render of hours of speech keeps memory flat.
struct BvhSink : motus::PoseSink {
  motus::BvhStreamWriter writer;
  BvhSink(const std::string& path, double fps) : writer(path, fps) {}
  void on_pose(const motus::TimedPose& tp) override { writer.write(tp.pose); }
};

struct RenderArgs {
  std::string audio, out_bvh, out_video, frames_dir, avatar, size = "1280x720";
  motus::cli::StyleArgs style;
};

int run_render(const RenderArgs& a) {
  using namespace motus;
  if (a.out_bvh.empty() && a.out_video.empty() && a.frames_dir.empty())
    throw InputError("motus render", "nothing to write: give --out-bvh, --out-video or --frames-dir");
  int width = 1280, height = 720;
  if (!a.out_video.empty() || !a.frames_dir.empty()) render::parse_size(a.size, width, height);
  auto source = open_audio_file(a.audio, 16000);  // validates the file before the model loads

  PipelineOptions o;
  o.mode = PipelineMode::kOffline;
  o.model_path = a.style.model;
  o.threads = a.style.threads;
  o.seed = a.style.seed;
  o.sampler.kind = a.style.sampler;
  o.sampler.steps = a.style.steps > 0 ? a.style.steps : 25;
  cli::apply_pipeline_options(o, a.style);
  if (!std::filesystem::exists(o.model_path)) throw InputError(o.model_path, "model file not found");
  auto model = std::shared_ptr<const Model>(Model::load(o.model_path));
  o.sampler.guidance = a.style.guidance >= 0 ? a.style.guidance : model->config().guidance;
  Pipeline p(model, o);
  cli::apply_style(p, a.style);
  // BVH streams to disk as poses arrive (memory stays flat for hours of speech); only the video
  // writer needs the whole clip.
  const bool want_video = !a.out_video.empty() || !a.frames_dir.empty();
  cli::ClipSink clip;
  if (want_video) p.add_sink(&clip);
  std::unique_ptr<BvhSink> bvh;
  if (!a.out_bvh.empty()) {
    bvh = std::make_unique<BvhSink>(a.out_bvh, static_cast<double>(kFeatureFps));
    p.add_sink(bvh.get());
  }
  AudioChunk chunk;
  while (source->read(chunk)) p.feed_audio(chunk.samples.data(), chunk.samples.size(), kAudioRate, chunk.capture_time);
  p.finish();
  clip.clip.meta.source = "generated";
  clip.clip.meta.file = a.audio;
  const PipelineStats st = p.stats();
  const double secs = static_cast<double>(st.frames) / kFeatureFps;
  spdlog::info("render: {} frames ({:.1f} s) from {} windows, model {:.1f} s ({:.2f}x real time)", st.frames, secs,
               st.windows, st.model_seconds, secs > 0 ? st.model_seconds / secs : 0.0);
  if (bvh) {
    bvh->writer.close();
    std::printf("wrote %s (%lld frames)\n", a.out_bvh.c_str(), static_cast<long long>(bvh->writer.frames()));
  }
  if (want_video && !a.avatar.empty()) {
    // Retarget every frame in order (the solver warm-starts from the previous frame), then
    // express the result as canonical poses that pose_avatar() turns into exactly the solution.
    const render::Avatar avatar = render::load_avatar(a.avatar);
    const RetargetSkeleton skel = render::retarget_skeleton(avatar);
    Retargeter solver(skel);
    for (int f = 0; f < clip.clip.frames(); ++f)
      clip.clip.set_pose(f, render::canonical_pose_for(skel, solver.solve(clip.clip.pose(f))));
    spdlog::info("render: retargeted {} frames onto {} ({} humanoid bones)", clip.clip.frames(), a.avatar, skel.size());
  }
  if (want_video) {
    render::VideoOptions v;
    v.out_video = a.out_video;
    v.frames_dir = a.frames_dir;
    v.avatar = a.avatar;
    v.width = width;
    v.height = height;
    v.audio_path = a.audio;
    const render::VideoResult r = render::render_clip_to_video(clip.clip, v);
    if (!r.video_path.empty())
      std::printf("wrote %s (%lld frames%s)\n", r.video_path.c_str(), static_cast<long long>(r.frames),
                  r.audio_muxed ? ", with speech" : "");
    if (!a.frames_dir.empty()) std::printf("wrote %s/ (%lld PNG frames)\n", a.frames_dir.c_str(), static_cast<long long>(r.frames));
  }
  return 0;
}

motus::cli::Command render_cmd("render", [](CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  app.description("Speech file -> gestures (offline): BVH and/or video");
  app.add_option("--audio", a->audio, "Speech (WAV/FLAC/OGG, any rate)")->required();
  app.add_option("--out-bvh", a->out_bvh, "Write the motion as BVH (canonical skeleton)");
  app.add_option("--out-video", a->out_video, "Write an MP4 of the avatar (speech muxed when ffmpeg exists)");
  app.add_option("--frames-dir", a->frames_dir, "Write numbered PNG frames here");
  app.add_option("--avatar", a->avatar, "VRM/glTF avatar (default: the built-in one)");
  app.add_option("--size", a->size, "Video size WxH")->capture_default_str();
  motus::cli::add_style_options(app, a->style);
  return [a]() { return run_render(*a); };
});

}  // namespace
