#include "runtime/stream/render_offline.h"

#include <algorithm>

#include "runtime/stream/features.h"

namespace motus {

void ClipSink::on_pose(const TimedPose& tp) {
  const int f = clip.frames();
  clip.resize(f + 1);
  clip.set_pose(f, tp.pose);
  faces.push_back(tp.face);
}

MotionClip render_offline(std::shared_ptr<const Model> model, const float* pcm16k, size_t n,
                          const PipelineOptions& options, PipelineStats* stats,
                          const std::function<void(double)>& progress, std::vector<FaceWeights>* faces) {
  PipelineOptions o = options;
  o.mode = PipelineMode::kOffline;
  Pipeline p(std::move(model), o);
  p.set_style(o.emotion, o.identity);
  ClipSink sink;
  sink.clip.fps = kFeatureFps;
  p.add_sink(&sink);
  // Fed a second at a time (the poses do not depend on the chunking) so progress can be told.
  for (size_t at = 0; at < n;) {
    const size_t k = std::min<size_t>(kAudioRate, n - at);
    p.feed_audio(pcm16k + at, k, kAudioRate, static_cast<double>(at) / kAudioRate);
    at += k;
    if (progress) progress(static_cast<double>(at) / kAudioRate);
  }
  p.finish();
  if (stats) *stats = p.stats();
  if (faces) *faces = std::move(sink.faces);
  return std::move(sink.clip);
}

}  // namespace motus
