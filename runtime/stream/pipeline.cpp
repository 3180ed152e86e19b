#include "runtime/stream/pipeline.h"

#include <cmath>
#include <cstdio>

#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/stream/live_idle.h"
#include "runtime/stream/pipeline_live.h"
#include "runtime/stream/pipeline_offline.h"
#include "runtime/stream/pose_smoother.h"
#include "runtime/stream/scheduler_model.h"

namespace motus {

struct Pipeline::Impl {
  PipelineOptions opt;
  SamplerSettings sampler;  // opt.sampler resolved for the mode
  std::shared_ptr<const Model> model;
  std::unique_ptr<WindowModel> wm;
  IdleMotion idle;
  std::unique_ptr<ModePipeline> mode;
  bool started = false, finished = false;

  explicit Impl(const PipelineOptions& o) : opt(o) {}

  void setup() {
    const bool is_live = opt.mode == PipelineMode::kLive;
    const int max_frames = is_live ? opt.live.window : opt.offline.window;
    const int max_batch = is_live ? 1 : opt.offline_batch;
    const int threads = opt.threads > 0 ? opt.threads : is_live ? kLiveDefaultThreads : 0;
    if (!wm) wm = make_generator_model(model, threads, max_batch, max_frames);
    // "The model's default" resolved here, once, for every caller: the file's offline or live
    // settings, or the fallbacks for a WindowModel without a file.
    sampler = resolve_sampler(model ? &model->config() : nullptr, is_live, opt.sampler);
    attach_exemplars(sampler, opt.sampler, opt.exemplars.get());
    double hz = opt.smooth_hz;
    if (hz < 0) hz = model ? model->config().default_smooth(is_live) : 0.0;
    check_style(opt.emotion, opt.identity);
    if (is_live) mode = std::make_unique<LivePipeline>(*wm, opt, sampler, hz);
    else mode = std::make_unique<OfflinePipeline>(*wm, opt, sampler, hz);
  }

  void check_style(int e, int i) const {
    if (e < 0 || e >= static_cast<int>(wm->emotions().size()))
      throw ArgumentError("emotion", ": index " + std::to_string(e) + " out of range (the model has " +
                                      std::to_string(wm->emotions().size()) + ")");
    if (i < 0 || i >= static_cast<int>(wm->identities().size()))
      throw ArgumentError("identity", ": index " + std::to_string(i) + " out of range (the model has " +
                                       std::to_string(wm->identities().size()) + ")");
  }
};

Pipeline::Pipeline(const PipelineOptions& options) : impl_(std::make_unique<Impl>(options)) {
  impl_->model = load_model_shared(options.model_path);
  impl_->setup();
}

Pipeline::Pipeline(std::shared_ptr<const Model> model, const PipelineOptions& options)
    : impl_(std::make_unique<Impl>(options)) {
  impl_->model = std::move(model);
  impl_->setup();
}

Pipeline::Pipeline(std::unique_ptr<WindowModel> model, const PipelineOptions& options)
    : impl_(std::make_unique<Impl>(options)) {
  impl_->wm = std::move(model);
  impl_->setup();
}

Pipeline::~Pipeline() = default;

void Pipeline::start() {
  Impl& m = *impl_;
  if (m.started) return;
  m.started = true;
  m.mode->start();
}

bool Pipeline::feed_audio(const float* samples, size_t n, int sample_rate, double capture_time) {
  Impl& m = *impl_;
  if (m.finished) throw InputError("audio", "fed after finish()");
  if (!m.started) start();
  if (sample_rate <= 0) throw InputError("audio", "sample rate must be positive");
  if (capture_time < 0) capture_time = now_seconds() - static_cast<double>(n) / sample_rate;
  return m.mode->feed(samples, n, sample_rate, capture_time);
}

void Pipeline::finish() {
  Impl& m = *impl_;
  if (m.finished) return;
  if (!m.started) start();
  m.finished = true;
  m.mode->finish();
}

bool Pipeline::poll_pose(TimedPose& out) { return impl_->mode->publisher().queue().try_pop(out); }
bool Pipeline::wait_pose(TimedPose& out, double timeout_s) {
  return impl_->mode->publisher().queue().pop_wait(out, timeout_s);
}
void Pipeline::add_sink(PoseSink* sink) { impl_->mode->publisher().add_sink(sink); }

void Pipeline::set_style(int emotion, int identity) {
  Impl& m = *impl_;
  m.check_style(emotion, identity);
  m.mode->set_style(emotion, identity);
}

void Pipeline::set_guidance(float guidance) {
  check_guidance(guidance);
  impl_->mode->set_guidance(guidance);
}

float Pipeline::guidance() const { return impl_->mode->guidance(); }

void Pipeline::set_smoothing(double cutoff_hz) {
  check_smooth_cutoff(cutoff_hz, kFeatureFps, "smoothing");
  impl_->mode->set_smoothing(cutoff_hz);
}

double Pipeline::smoothing() const { return impl_->mode->smoothing(); }

int Pipeline::emotion_index(const std::string& s) const {
  return resolve_style_name(impl_->wm->emotions(), s, "emotion");
}
int Pipeline::identity_index(const std::string& s) const {
  return resolve_style_name(impl_->wm->identities(), s, "identity");
}

PipelineStats Pipeline::stats() const {
  const Impl& m = *impl_;
  PipelineStats s;
  s.poses_dropped = static_cast<int64_t>(m.mode->publisher().queue().dropped());
  s.smooth_hz = m.mode->smoothing();
  s.sampler_steps = m.sampler.steps;
  s.retrieval = retrieval_name(m.sampler.retrieval);
  s.retrieval_strength = m.sampler.retrieval_strength;
  // The engine's counters belong to the model thread while a live stream runs: read when done.
  const GeneratorStats* g = m.wm->generator_stats();
  if (g && m.finished) {
    s.retrieval_windows = g->retrievals;
    s.retrieval_cpu_ms_per_window = g->retrievals ? 1e3 * g->retrieval_cpu_seconds / g->retrievals : 0.0;
  }
  m.mode->stats(s);
  return s;
}

std::string Pipeline::error() const { return impl_->mode->error(); }
bool Pipeline::failed() const { return impl_->mode->failed(); }
uint64_t Pipeline::audio_dropped() const { return impl_->mode->audio_dropped(); }

const Model* Pipeline::model() const { return impl_->model.get(); }
const PipelineOptions& Pipeline::options() const { return impl_->opt; }
const Pose& Pipeline::idle_pose() const { return impl_->idle.base(); }

}  // namespace motus
