#include "runtime/stream/render_offline.h"

#include "runtime/stream/features.h"

namespace motus {

void ClipSink::on_pose(const TimedPose& tp) {
  const int f = clip.frames();
  clip.resize(f + 1);
  clip.set_pose(f, tp.pose);
  faces.push_back(tp.face);
}

MotionClip render_offline(std::shared_ptr<const Model> model, const float* pcm16k, size_t n,
                          const PipelineOptions& options, PipelineStats* stats) {
  PipelineOptions o = options;
  o.mode = PipelineMode::kOffline;
  Pipeline p(std::move(model), o);
  p.set_style(o.emotion, o.identity);
  ClipSink sink;
  sink.clip.fps = kFeatureFps;
  p.add_sink(&sink);
  if (n > 0) p.feed_audio(pcm16k, n, kAudioRate, 0.0);
  p.finish();
  if (stats) *stats = p.stats();
  return std::move(sink.clip);
}

}  // namespace motus
