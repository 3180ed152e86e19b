#include "runtime/stream/scheduler_live.h"

#include <algorithm>
#include <cmath>

#include "runtime/logger.h"

#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/motion/representation.h"

namespace motus {

namespace {
constexpr double kTick = 1.0 / kFeatureFps;
// The tick thread's wake-up period: new audio launches a window, a finished window is taken in
// and a due frame goes out within this much (a 1/30 s grid cost up to a frame at each step).
constexpr double kPollSeconds = 0.005;

// A window is due every hop frames; a model slower than that falls further behind with every
// window, and a longer playout delay only postpones the misses. Said once, at start, with a hop
// that fits: a longer window costs about in proportion to its frames, so with a 1.25x margin a
// hop h fits when r (context + lookahead + h) <= h ticks, r = 1.25 t_model / window per frame.
void warn_if_slower_than_hop(const LivePlan& p, double t_model) {
  const double budget = p.hop() * kTick;
  if (t_model <= budget) return;
  const double r = 1.25 * t_model / p.window;
  if (r < kTick) {
    const int hop = std::max(p.hop() + 1, static_cast<int>(std::ceil(r * (p.context + p.lookahead) / (kTick - r))));
    logger().warn("live: the model takes {:.0f} ms a window on this machine, more than the {:.0f} ms between windows "
                 "(one every {} frames): windows will be late and counted as misses. A longer hop keeps up: "
                 "a live window of {} frames (a window every {} frames, {:.0f} ms more delay), or a faster model",
                 t_model * 1e3, budget * 1e3, p.hop(), p.context + p.lookahead + hop, hop, (hop - p.hop()) * kTick * 1e3);
  } else {
    logger().warn("live: the model takes {:.0f} ms a {}-frame window on this machine, slower than real time: windows "
                 "will be late and counted as misses whatever the hop; use a faster model or fewer sampler steps",
                 t_model * 1e3, p.window);
  }
}

const LiveSettings& checked(const LiveSettings& s) {
  s.plan.validate();
  return s;
}
}  // namespace

LiveScheduler::LiveScheduler(WindowModel& model, const LiveSettings& settings, PosePublisher& out)
    : model_(model),
      s_(checked(settings)),
      out_(out),
      capture_(settings.ring_seconds),
      worker_(model, settings.plan.window),
      track_(settings.plan, idle_) {
  guidance_.store(s_.sampler.guidance);
  // The poses a frame goes through take their size now, not on the first frame that needs them.
  frame_.pose = idle_scratch_ = last_published_ = idle_.base();
  if (model_.rep_dim() != kRepDim)
    throw InputError("model", "motion representation has " + std::to_string(model_.rep_dim()) +
                                  " columns, this runtime expects " + std::to_string(kRepDim));
}

LiveScheduler::~LiveScheduler() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  done_cv_.notify_all();
  if (tick_thread_.joinable()) tick_thread_.join();
}

double LiveScheduler::warm_up() {
  // Windows of silence measure the model's time per window on this machine (and warm the
  // engine's scratch) before any speech is waiting on it. The median is the estimate, so that
  // one window slowed by a neighbour starting up (a renderer compiling shaders, say) does not
  // inflate the delay for the whole stream: the playout delay adapts to what the stream's
  // windows actually take.
  ModelWorker::Job& job = worker_.job();
  feats_.copy(-s_.plan.window - 1, s_.plan.window, job.features.data());
  return worker_.measure(job.features.data(), s_.seed, s_.sampler, 6);
}

void LiveScheduler::start() {
  if (started_) return;
  started_ = true;
  double delay = s_.playout_delay, warmup = 0;
  const bool measured = delay <= 0;
  if (measured) {
    const double t_model = warm_up();
    // A window's first committed frame waits for hop + lookahead frames of speech and the
    // extractor's lookahead, then for the model, plus up to one poll to launch it and one to take
    // its result in. 1.5x the model time and two ticks absorb jitter from other work on the same
    // cores (rendering, capture, other processes); the renderers run at a lower priority than
    // the model (live_offscreen.cpp), so this margin is for the model's own variation. It is the
    // floor: a stream whose windows take longer raises the delay from there (playout_delay.h).
    delay = (s_.plan.hop() + s_.plan.lookahead) * kTick + static_cast<double>(FeatureExtractor::lookahead_samples()) / kAudioRate +
             2 * kPollSeconds + 1.5 * t_model + 2 * kTick;
    logger().debug("live: model {:.0f} ms per {}-frame window, playout delay {:.0f} ms", t_model * 1e3, s_.plan.window,
                  delay * 1e3);
    warn_if_slower_than_hop(s_.plan, t_model);
    warmup = t_model;
  }
  playout_.reset(delay, measured);
  reported_delay_ = delay;
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    counters_.playout_delay = counters_.playout_initial = counters_.playout_max = delay;
    counters_.window_budget = s_.plan.hop() * kTick;
    counters_.warmup_window = warmup;
  }
  use_smoothing(s_.smooth_hz);
  worker_.start();
  tick_thread_ = std::thread([this] { tick_main(); });
}

std::string LiveScheduler::error() const {
  if (!failed()) return {};
  std::lock_guard<std::mutex> lock(mu_);
  return error_;
}

void LiveScheduler::fail(const std::string& message) {
  // The stream cannot go on: record why, then end it the way a finished stream ends so that
  // finish(), wait_pose() and the host's polling all return instead of waiting forever.
  logger().error("live: stream stopped: {}", message);
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (error_.empty()) error_ = message;
    failed_.store(true, std::memory_order_release);
    ended_ = true;
  }
  done_cv_.notify_all();
  try {
    out_.end();
  } catch (...) {
  }
}

void LiveScheduler::end_stream() {
  out_.end();
  {
    std::lock_guard<std::mutex> lock(mu_);
    ended_ = true;
  }
  done_cv_.notify_all();
}

void LiveScheduler::finish() {
  capture_.finish();
  if (!started_) return;
  std::unique_lock<std::mutex> lock(mu_);
  done_cv_.wait(lock, [&] { return ended_ || stop_; });
}

LiveCounters LiveScheduler::counters() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  LiveCounters c = counters_;
  c.audio_dropped = capture_.dropped();
  c.audio_guarded = capture_.guarded();
  return c;
}

LatencySummary LiveScheduler::latency() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return latency_.summary();
}

LatencySummary LiveScheduler::window_times() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return window_ms_.summary();
}

LatencySummary LiveScheduler::mouth_latency() const {
  std::lock_guard<std::mutex> lock(stats_mu_);
  return mouth_latency_.summary();
}

void LiveScheduler::tick_main() {
  // Nothing may escape this thread: an exception here would terminate the host process.
  try {
    while (!stop_ && !ended_) {
      const double now = now_seconds();
      step(now);
      sleep_until_seconds(now + kPollSeconds);
    }
  } catch (const std::exception& e) {
    fail(e.what());
  } catch (...) {
    fail("unknown exception on the motion tick thread");
  }
}

void LiveScheduler::drain_audio() {
  // Cleaned 16 kHz samples: heard by the lip sync first (its short path), then the features.
  const bool complete = capture_.drain([this](float* pcm, size_t n, double capture_end) {
    mouth_.hear(pcm, n, capture_end);
    extractor_.push(pcm, n);
  });
  if (complete) {
    extractor_.finish();
    total_ = frame_count(capture_.consumed());
  }
  frames_tmp_.clear();
  if (extractor_.pop(frames_tmp_) > 0) {
    feats_.append(frames_tmp_);
    energy_.append(frames_tmp_);
  }
  if (total_ >= 0 && !feats_.finished()) feats_.finish();
}

double LiveScheduler::capture_time(int64_t frame) const {
  return capture_.sample_time(frame_center(std::max<int64_t>(frame, 0))) + (frame < 0 ? frame * kTick : 0.0);
}

void LiveScheduler::take_window() {
  ModelWorker::Result r;
  if (!worker_.take(r)) return;
  model_busy_ = false;
  if (r.ok) playout_.on_window(capture_time(s_.plan.commit_begin(r.k)), now_seconds());
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    counters_.model_seconds += r.seconds;
    if (r.ok) {
      window_ms_.add(r.seconds);
      counters_.min_slack = playout_.min_slack();
      ++counters_.windows;
    }
  }
  // A failed window is handled like a late one that never came.
  if (r.ok) track_.integrate(r.k, r.rep);
}

void LiveScheduler::maybe_launch() {
  if (model_busy_) return;
  const LivePlan& p = s_.plan;
  // Windows whose every frame has already gone out (on the miss path) are not worth running.
  while (p.commit_end(next_k_) <= f_pub_) {
    const bool missed = recovery_.skipped(next_k_);
    std::lock_guard<std::mutex> lock(stats_mu_);
    counters_.misses += missed;
    ++counters_.skipped_windows;
    ++next_k_;
  }
  const int64_t k = next_k_;
  if (total_ >= 0 && p.commit_begin(k) >= total_) return;
  if (!feats_.finished() && feats_.available() < p.needed_end(k)) return;

  // The window's speech, and its first `context` frames clamped to the motion already there.
  ModelWorker::Job& job = worker_.job();
  const int C = p.context;
  const int64_t first = p.first(k);
  job.k = k;
  feats_.copy(first, p.window, job.features.data());
  track_.encode_context(first, C, job.known.data());
  std::fill(job.known.begin() + static_cast<std::ptrdiff_t>(C) * kRepDim, job.known.end(), 0.0f);
  std::fill(job.mask.begin(), job.mask.end(), 0);
  std::fill(job.mask.begin(), job.mask.begin() + C, 1);
  const uint64_t style = style_.load();
  job.req.emotion = static_cast<int>(static_cast<uint32_t>(style >> 32));
  job.req.identity = static_cast<int>(static_cast<uint32_t>(style));
  job.req.seed = window_seed(s_.seed, k);
  job.req.stream_frame = first;
  job.sampler = s_.sampler;
  job.sampler.guidance = guidance_.load();
  worker_.submit();
  model_busy_ = true;
  ++next_k_;
  feats_.drop_before(p.first(next_k_));
}

void LiveScheduler::use_smoothing(double cutoff_hz) {
  track_.set_smoothing(cutoff_hz);
  smooth_lag_ = track_.smooth_lag_seconds();
}

void LiveScheduler::publish_frame(int64_t f) {
  TimedPose& tp = frame_;
  tp.frame = f;
  tp.time = static_cast<double>(f) * kTick;
  tp.capture_time = capture_time(f);
  const Pose* model = track_.committed(f) ? &track_.model_pose(f) : nullptr;
  bool missed = false;
  recovery_.next_into(f, model, have_published_ ? &last_published_ : nullptr, idle_, f / s_.plan.hop(), tp.source,
                      missed, tp.pose);
  track_.published(tp.pose);  // context and holds continue the motion before the gate
  const double idle_w = gate_.next(energy_.take(f));
  if (idle_w > 0) {
    apply_idle_in_place(tp.pose, idle_, f, idle_w, idle_scratch_);
    if (idle_w >= 1.0 && tp.source == PoseSource::kModel) tp.source = PoseSource::kIdle;
  }
  last_published_ = tp.pose;
  have_published_ = true;
  tp.publish_time = now_seconds();
  MouthState mouth;
  double mouth_capture = 0;
  const bool heard = mouth_.next(mouth, mouth_capture);
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    counters_.misses += missed;
    latency_.add(tp.publish_time - tp.capture_time);
    if (heard) mouth_latency_.add(now_seconds() - mouth_capture);
    ++counters_.frames;
    if (tp.source == PoseSource::kHold || tp.source == PoseSource::kBlendIn) ++counters_.hold_frames;
  }
  out_.publish(tp, mouth);
}

void LiveScheduler::publish_due(double now) {
  if (const double hz = smooth_request_.exchange(-1.0); hz >= 0) use_smoothing(hz);
  while ((total_ < 0 || f_pub_ < total_) && now >= capture_time(f_pub_) + playout_.current()) {
    publish_frame(f_pub_);
    ++f_pub_;
    playout_.next_frame(now);  // the delay for the next frame
  }
  if (playout_.current() != reported_delay_) {
    reported_delay_ = playout_.current();
    std::lock_guard<std::mutex> lock(stats_mu_);
    counters_.playout_delay = reported_delay_;
    counters_.playout_max = playout_.max_used();
  }
  // The committed track is needed from the next window's context on, and for what is unpublished.
  track_.drop_before(std::min(f_pub_, s_.plan.first(next_k_)));
}

void LiveScheduler::step(double now) {
  drain_audio();
  if (!capture_.started()) {
    if (total_ >= 0) end_stream();  // the input ended before any speech arrived
    return;
  }
  take_window();
  maybe_launch();
  publish_due(now);
  // Anchors older than the next frame to publish are no longer needed.
  capture_.forget_before(frame_center(f_pub_));
  if (total_ >= 0 && f_pub_ >= total_) end_stream();
}

}  // namespace motus
