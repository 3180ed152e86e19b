// `motus render`: speech file in, motion out (BVH, and video through the renderer), offline:
// 300-frame windows, stride 270, 30-frame cross-fades, batched. With --avatar the video shows
// the motion retargeted onto that avatar's rest pose and proportions (Ceres solver), as
// `motus live --avatar` does; the BVH stays on the canonical skeleton.
#include <cstdio>
#include <filesystem>
#include <optional>

#include <spdlog/spdlog.h>

#include "checks.h"
#include "face_csv.h"
#include "cli.h"
#include "runtime/error.h"
#include "runtime/motion/bvh.h"
#include "runtime/model/model.h"
#include "runtime/render/avatar.h"
#include "runtime/render/avatar_retarget.h"
#include "video_cli.h"
#include "runtime/render/video.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "progress.h"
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
  std::string audio, out_bvh, out_face;
  motus::cli::VideoArgs video;
  motus::cli::StyleArgs style;
};

int run_render(const RenderArgs& a) {
  using namespace motus;
  if (a.out_bvh.empty() && a.out_face.empty() && !a.video.wanted())
    throw cli::UsageError("nothing to write: give --out-bvh, --out-face, --out-video or --frames-dir");
  const bool want_video = a.video.wanted();
  // Everything that can be wrong is checked before the model runs: outputs, video options, the
  // avatar, the audio file, the style and model options.
  cli::check_output_file(a.out_bvh, "--out-bvh");
  cli::check_output_file(a.out_face, "--out-face");
  cli::check_video_outputs(a.video);
  const render::VideoOptions video = want_video ? cli::video_options(a.video, a.audio) : render::VideoOptions{};
  std::optional<render::Avatar> avatar;
  RetargetSkeleton avatar_skel;
  if (want_video && !a.video.avatar.empty()) {
    avatar = render::load_avatar(a.video.avatar);
    avatar_skel = render::retarget_skeleton(*avatar);
  }
  auto source = open_audio_file(a.audio, 16000);

  PipelineOptions o;
  auto model = cli::configure_pipeline(o, a.style, PipelineMode::kOffline);
  Pipeline p(model, o);
  cli::apply_style(p, a.style);
  // BVH streams to disk as poses arrive (memory stays flat for hours of speech); only the video
  // writer needs the whole clip.
  cli::ClipSink clip;
  if (want_video) p.add_sink(&clip);
  std::unique_ptr<BvhSink> bvh;
  if (!a.out_bvh.empty()) {
    bvh = std::make_unique<BvhSink>(a.out_bvh, static_cast<double>(kFeatureFps));
    p.add_sink(bvh.get());
  }
  std::unique_ptr<cli::FaceCsvSink> face;
  if (!a.out_face.empty()) {
    face = std::make_unique<cli::FaceCsvSink>(a.out_face);
    p.add_sink(face.get());
  }
  AudioChunk chunk;
  {
    cli::ProgressLine progress("render: model", audio_file_seconds(a.audio), "s");
    double fed = 0;
    while (source->read(chunk)) {
      p.feed_audio(chunk.samples.data(), chunk.samples.size(), kAudioRate, chunk.capture_time);
      fed += static_cast<double>(chunk.samples.size()) / kAudioRate;
      progress.update(fed);
    }
    p.finish();
  }
  clip.clip.meta.source = "generated";
  clip.clip.meta.file = a.audio;
  const PipelineStats st = p.stats();
  const double secs = static_cast<double>(st.frames) / kFeatureFps;
  spdlog::info("render: {} frames ({:.1f} s) from {} windows, model {:.1f} s ({:.2f}x real time), smoothing {}",
               st.frames, secs, st.windows, st.model_seconds, secs > 0 ? st.model_seconds / secs : 0.0,
               cli::smoothing_label(st));
  if (st.retrieval != "off")
    spdlog::info("render: retrieval {} (strength {:g}): {} of {} windows took capture from the motion library",
                 st.retrieval, st.retrieval_strength, st.retrieval_windows, st.windows);
  if (bvh) {
    bvh->writer.close();
    std::printf("wrote %s (%lld frames)\n", a.out_bvh.c_str(), static_cast<long long>(bvh->writer.frames()));
  }
  if (face) {
    face->close();
    std::printf("wrote %s (%lld frames)\n", a.out_face.c_str(), face->rows());
  }
  if (avatar) {
    render::fit_clip_to_avatar(clip.clip, avatar_skel);
    spdlog::info("render: retargeted {} frames onto {} ({} humanoid bones)", clip.clip.frames(), a.video.avatar,
                 avatar_skel.size());
  }
  if (want_video) {
    cli::ProgressLine progress("render: video", clip.clip.frames(), "frames");
    render::VideoOptions vo = video;
    vo.faces = clip.faces;
    vo.progress = [&progress](int64_t done, int64_t) {
      progress.update(static_cast<double>(done));
      return true;
    };
    const render::VideoResult r = render::render_clip_to_video(clip.clip, vo);
    progress.finish();
    if (!r.video_path.empty())
      std::printf("wrote %s (%lld frames%s)\n", r.video_path.c_str(), static_cast<long long>(r.frames),
                  r.audio_muxed ? ", with speech" : "");
    if (!a.video.frames_dir.empty()) std::printf("wrote %s/ (%lld PNG frames)\n", a.video.frames_dir.c_str(), static_cast<long long>(r.frames));
  }
  return 0;
}

motus::cli::Command render_cmd("render", [](CLI::App& app) {
  auto a = std::make_shared<RenderArgs>();
  app.description("Speech file -> gestures (offline): BVH and/or video");
  app.add_option("--audio", a->audio, "Speech (WAV/FLAC/OGG, any rate)")->required();
  app.add_option("--out-bvh", a->out_bvh, "Write the motion as BVH (canonical skeleton)");
  app.add_option("--out-face", a->out_face, "Write the face (presets, Look* weights, gaze) per frame as CSV");
  motus::cli::add_video_options(app, a->video);
  motus::cli::add_style_options(app, a->style);
  return [a]() { return run_render(*a); };
});

}  // namespace
