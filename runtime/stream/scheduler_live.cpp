#include "runtime/stream/scheduler_live.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "runtime/logger.h"

#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/motion/representation.h"
#include "runtime/stream/blend.h"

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
}  // namespace

LiveScheduler::LiveScheduler(WindowModel& model, const LiveSettings& settings, Publish publish, End on_end)
    : model_(model),
      s_(settings),
      publish_(std::move(publish)),
      on_end_(std::move(on_end)),
      capture_(settings.ring_seconds),
      worker_(model) {
  s_.plan.validate();
  guidance_.store(s_.sampler.guidance);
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
  // engine's scratch) before any speech is waiting on it. The first run pays for first-touch
  // page faults; the median of the rest is the estimate, so that one window slowed by a
  // neighbour starting up (a renderer compiling shaders, say) does not inflate the delay for the
  // whole stream: the playout delay adapts to what the stream's windows actually take.
  const int W = s_.plan.window;
  std::vector<float> f(static_cast<size_t>(W) * kFeatureDim);
  feats_.copy(-W - 1, W, f.data());
  WindowRequest r;
  r.features = f.data();
  r.frames = W;
  r.seed = s_.seed;
  constexpr int kRuns = 6;
  std::vector<double> t;
  for (int i = 0; i < kRuns; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    model_.generate(std::span<const WindowRequest>(&r, 1), s_.sampler);
    if (i > 0) t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  logger().debug("live: warm-up windows {:.1f} .. {:.1f} ms", t.front() * 1e3, t.back() * 1e3);
  return t[t.size() / 2];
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
    ended_ = true;
  }
  done_cv_.notify_all();
  try {
    if (on_end_) on_end_();
  } catch (...) {
  }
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

void LiveScheduler::tick_main() {
  // Nothing may escape this thread: an exception here would terminate the host process.
  try {
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (stop_ || ended_) break;
      }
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
    if (s_.on_audio) s_.on_audio(pcm, n, capture_end);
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

const Pose& LiveScheduler::reference(int64_t f) const {
  if (f >= ideal_first_ && f < ideal_first_ + static_cast<int64_t>(ideal_.size()))
    return ideal_[static_cast<size_t>(f - ideal_first_)];
  if (f >= history_first_ && f < history_first_ + static_cast<int64_t>(history_.size()))
    return history_[static_cast<size_t>(f - history_first_)];
  if (!history_.empty() && f >= history_first_) return history_.back();
  return idle_.base();
}

void LiveScheduler::integrate(ModelWorker::Result&& r) {
  const LivePlan& p = s_.plan;
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    counters_.model_seconds += r.seconds;
    if (!r.rep.empty()) ++counters_.windows;
  }
  if (r.rep.empty()) return;  // a failed window is handled like a late one that never came
  const int64_t first = p.first(r.k);
  Pose start = reference(first);
  if (first < 0) start = idle_.at(first);
  std::vector<Pose> win = decode_window(r.rep, p.window, &start);
  const int64_t cb = p.commit_begin(r.k), ce = p.commit_end(r.k);
  // The ideal track must be contiguous: a skipped window leaves a gap filled by what was published.
  const int64_t ideal_end = ideal_first_ + static_cast<int64_t>(ideal_.size());
  if (ideal_.empty() || ideal_end < cb) {
    ideal_.clear();
    ideal_first_ = cb;
  } else if (ideal_end > cb) {
    ideal_.resize(static_cast<size_t>(cb - ideal_first_));
  }
  for (int64_t f = cb; f < ce; ++f) {
    Pose pose = win[static_cast<size_t>(f - first)];
    const int64_t j = f - lookahead_first_;
    if (j >= 0 && j < static_cast<int64_t>(lookahead_.size()))
      pose = blend_poses(lookahead_[static_cast<size_t>(j)], pose, p.weight(r.k, f));
    ideal_.push_back(std::move(pose));
  }
  lookahead_.assign(win.begin() + (ce - first), win.end());
  lookahead_first_ = ce;
}

void LiveScheduler::maybe_launch(double now) {
  (void)now;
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

  ModelWorker::Job job;
  job.k = k;
  const int W = p.window, C = p.context;
  const int64_t first = p.first(k);
  job.features.resize(static_cast<size_t>(W) * kFeatureDim);
  feats_.copy(first, W, job.features.data());
  std::vector<Pose> ctx(static_cast<size_t>(C));
  for (int i = 0; i < C; ++i) ctx[i] = first + i < 0 ? idle_.at(first + i) : reference(first + i);
  std::vector<float> known = encode_poses(ctx);
  job.known.assign(static_cast<size_t>(W) * kRepDim, 0.0f);
  std::copy(known.begin(), known.end(), job.known.begin());
  job.mask.assign(W, 0);
  std::fill(job.mask.begin(), job.mask.begin() + C, 1);
  job.req.frames = W;
  const uint64_t style = style_.load();
  job.req.emotion = static_cast<int>(static_cast<uint32_t>(style >> 32));
  job.req.identity = static_cast<int>(static_cast<uint32_t>(style));
  job.req.seed = window_seed(s_.seed, k);
  job.sampler = s_.sampler;
  job.sampler.guidance = guidance_.load();
  worker_.submit(std::move(job));
  model_busy_ = true;
  ++next_k_;
  feats_.drop_before(p.first(next_k_));
}

void LiveScheduler::use_smoothing(double cutoff_hz) {
  smoother_ = PoseSmoother(cutoff_hz, kFeatureFps);
  // Run ahead by the filter's lag, rounded, as far as the lookahead reaches.
  const int advance = std::min(static_cast<int>(std::lround(smoother_.lag_seconds() * kFeatureFps)), s_.plan.lookahead);
  smooth_advance_ = advance;
  smooth_lag_ = smoother_.enabled() ? smoother_.lag_seconds() - advance * kTick : 0.0;
  smoothed_next_ = -1;  // restart on the next model frame
}

Pose LiveScheduler::smoothed_model_pose(int64_t f) {
  const Pose& raw = ideal_[static_cast<size_t>(f - ideal_first_)];
  if (!smoother_.enabled()) return raw;
  const int64_t ideal_end = ideal_first_ + static_cast<int64_t>(ideal_.size());
  // A new stretch of the track (start, or back from the miss path): the filter starts at rest
  // on it rather than ringing from where it left off.
  if (smoothed_next_ < 0 || smoothed_next_ > f + 1 + smooth_advance_ || smoothed_next_ < f || smoothed_next_ < ideal_first_) {
    smoother_.reset();
    smoothed_next_ = f;
  }
  const int64_t target = f + smooth_advance_;
  // Committed frames feed the filter for good; frames past them (the last window's lookahead,
  // replaced when the next window lands) only a copy of it.
  while (smoothed_next_ <= target && smoothed_next_ < ideal_end) {
    smoothed_out_ = ideal_[static_cast<size_t>(smoothed_next_ - ideal_first_)];
    smoother_.apply(smoothed_out_);
    ++smoothed_next_;
  }
  if (smoothed_next_ > target) return smoothed_out_;
  PoseSmoother ahead = smoother_;
  Pose in = ideal_.back(), out;
  for (int64_t g = smoothed_next_; g <= target; ++g) {
    const int64_t j = g - lookahead_first_;
    // Nothing known that far (no lookahead yet): the last known frame stands in.
    if (lookahead_first_ == ideal_end && j >= 0 && j < static_cast<int64_t>(lookahead_.size()))
      in = lookahead_[static_cast<size_t>(j)];
    out = in;
    ahead.apply(out);
  }
  return out;
}

void LiveScheduler::publish_due(double now) {
  const LivePlan& p = s_.plan;
  if (const double hz = smooth_request_.exchange(-1.0); hz >= 0) use_smoothing(hz);
  while ((total_ < 0 || f_pub_ < total_) && now >= capture_time(f_pub_) + playout_.current()) {
    const int64_t f = f_pub_;
    TimedPose tp;
    tp.frame = f;
    tp.time = static_cast<double>(f) * kTick;
    tp.capture_time = capture_time(f);
    const bool have = f >= ideal_first_ && f < ideal_first_ + static_cast<int64_t>(ideal_.size());
    const Pose ideal = have ? smoothed_model_pose(f) : Pose{};
    bool missed = false;
    tp.pose = recovery_.next(f, have ? &ideal : nullptr, have_published_ ? &last_published_ : nullptr, idle_,
                             f / p.hop(), tp.source, missed);
    if (missed) {
      std::lock_guard<std::mutex> lock(stats_mu_);
      ++counters_.misses;
    }
    history_.push_back(tp.pose);  // context and holds continue the motion before the gate
    const double idle_w = gate_.next(energy_.take(f));
    if (idle_w > 0) {
      tp.pose = apply_idle(tp.pose, idle_, f, idle_w);
      if (idle_w >= 1.0 && tp.source == PoseSource::kModel) tp.source = PoseSource::kIdle;
    }
    last_published_ = tp.pose;
    have_published_ = true;
    tp.publish_time = now_seconds();
    {
      std::lock_guard<std::mutex> lock(stats_mu_);
      latency_.add(tp.publish_time - tp.capture_time);
      ++counters_.frames;
      if (tp.source == PoseSource::kHold || tp.source == PoseSource::kBlendIn) ++counters_.hold_frames;
    }
    if (history_.size() > static_cast<size_t>(p.window)) {
      history_.pop_front();
      ++history_first_;
    }
    publish_(std::move(tp));
    ++f_pub_;
    playout_.next_frame(now);  // the delay for the next frame
  }
  if (playout_.current() != reported_delay_) {
    reported_delay_ = playout_.current();
    std::lock_guard<std::mutex> lock(stats_mu_);
    counters_.playout_delay = reported_delay_;
    counters_.playout_max = playout_.max_used();
  }
  // The ideal track is needed from the next window's context on, and for what is unpublished.
  const int64_t keep = std::min(f_pub_, p.first(next_k_));
  while (!ideal_.empty() && ideal_first_ < keep) {
    ideal_.pop_front();
    ++ideal_first_;
  }
}

void LiveScheduler::step(double now) {
  drain_audio();
  if (!capture_.started()) {
    if (total_ >= 0) {  // the input ended before any speech arrived
      std::lock_guard<std::mutex> lock(mu_);
      ended_ = true;
      done_cv_.notify_all();
      if (on_end_) on_end_();
    }
    return;
  }
  if (std::optional<ModelWorker::Result> r = worker_.take()) {
    model_busy_ = false;
    if (!r->rep.empty()) {
      playout_.on_window(capture_time(s_.plan.commit_begin(r->k)), now_seconds());
      std::lock_guard<std::mutex> lock(stats_mu_);
      window_ms_.add(r->seconds);
      counters_.min_slack = playout_.min_slack();
    }
    integrate(std::move(*r));
  }
  maybe_launch(now);
  publish_due(now);
  // Anchors older than the next frame to publish are no longer needed.
  capture_.forget_before(frame_center(f_pub_));
  if (total_ >= 0 && f_pub_ >= total_) {
    if (on_end_) on_end_();
    std::lock_guard<std::mutex> lock(mu_);
    ended_ = true;
    done_cv_.notify_all();
  }
}

}  // namespace motus
