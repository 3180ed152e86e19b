// The one offline path for a whole speech signal: the Pipeline in offline mode (300-frame
// windows, pose-space cross-fades, root continuity and root policy, silence gate, the aligned
// output low-pass) run over the samples, its poses collected into a clip. `motus render`
// drives the same Pipeline chunk by chunk with streaming sinks; `motus eval`, the C library's
// offline use and the Python binding (motus_engine.Engine.render, which motus_train.eval
// scores) call this, so every quality figure is of the motion render publishes.
#pragma once
#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

#include "runtime/motion/clip.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/pose_stream.h"

namespace motus {

class Model;

// Collects every published pose into a clip (30 fps, canonical skeleton), and its face.
struct ClipSink : PoseSink {
  MotionClip clip;
  std::vector<FaceWeights> faces;  // one per frame of `clip`
  void on_pose(const TimedPose& tp) override;
};

// Mono 16 kHz samples -> the motion `motus render` makes of them with these options (mode is
// forced to offline). `progress`, when set, hears the seconds of speech fed so far. Throws
// InputError for bad samples or options, like the Pipeline. `faces`, when set, gets the face
// published with each frame.
MotionClip render_offline(std::shared_ptr<const Model> model, const float* pcm16k, size_t n,
                          const PipelineOptions& options, PipelineStats* stats = nullptr,
                          const std::function<void(double)>& progress = {},
                          std::vector<FaceWeights>* faces = nullptr);

}  // namespace motus
