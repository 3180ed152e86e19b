// extern "C" edge of libmotus: argument checks, exception capture, and the translation between
// the Pipeline's C++ types and include/motus.h's plain structs. No logic of its own.
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <string>

#include "apps/plugin/motus_c_errors.h"
#include "include/motus.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/motion/skeleton.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/scheduler_model.h"

static_assert(MOTUS_BONE_COUNT == motus::kCanonicalBones, "motus.h bone count out of date");

using motus::capi::ErrorSlot;
using motus::capi::guarded;

struct motus_context {
  std::unique_ptr<motus::Pipeline> pipeline;
  motus_space space = MOTUS_SPACE_UNITY;
  ErrorSlot error;
  std::atomic<int> sample_rate{0};
  std::atomic<uint64_t> poses_out{0};
  // poll_pose(now) may look at a pose that is not due yet: it waits here for the next poll.
  std::mutex poll_mu;
  motus::TimedPose held;
  bool has_held = false;
};

namespace {

int fail(ErrorSlot& slot, int status, const std::string& message) {
  slot.set(message);
  return status;
}

void write_pose(const motus::TimedPose& tp, motus_space space, motus_pose* out) {
  out->time = tp.time;
  // Unity space mirrors X: positions negate x, quaternions negate y and z (docs/plugin.md).
  const float sx = space == MOTUS_SPACE_UNITY ? -1.0f : 1.0f;
  out->root_position[0] = sx * tp.pose.root_position.x;
  out->root_position[1] = tp.pose.root_position.y;
  out->root_position[2] = tp.pose.root_position.z;
  for (int b = 0; b < MOTUS_BONE_COUNT; ++b) {
    const glm::quat q = glm::normalize(tp.pose.rotations[b]);
    out->rotations[b][0] = q.x;
    out->rotations[b][1] = sx * q.y;
    out->rotations[b][2] = sx * q.z;
    out->rotations[b][3] = q.w;
  }
}

template <class E>
int enum_as_int(const E& e) {
  static_assert(sizeof(E) == sizeof(int));
  int v;
  std::memcpy(&v, &e, sizeof v);
  return v;
}

// A stream whose library thread failed has ended; every later call says why (motus.h).
int stream_failed(motus_context* ctx) {
  const std::string e = ctx->pipeline->error();
  if (e.empty()) return MOTUS_OK;
  return fail(ctx->error, MOTUS_ERR_RUNTIME, "stream stopped: " + e);
}

// For calls whose every InputError is about the caller's own argument (an id out of range, a
// weight or cutoff outside its band), not a bad file: MOTUS_ERR_INVALID_ARGUMENT with its message.
template <class Fn>
int guarded_argument(ErrorSlot& err, Fn&& fn) noexcept {
  return guarded(err, [&] {
    try {
      return fn();
    } catch (const motus::InputError& e) {
      throw std::invalid_argument(e.what());
    }
  });
}

// The getters' shared checks: a context, an output pointer, then *out = get().
template <class Get>
int get_float(motus_context* ctx, float* out, const char* fn, Get&& get) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (!out) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, std::string(fn) + ": out is NULL");
  return guarded(ctx->error, [&] {
    *out = static_cast<float>(get());
    return MOTUS_OK;
  });
}

}  // namespace

extern "C" {

motus_params motus_default_params(void) {
  motus_params p{};
  p.threads = 0;
  p.sampler_steps = 0;
  p.guidance = -1.0f;
  p.emotion = 0;
  p.identity = 0;
  p.seed = 0;
  p.space = MOTUS_SPACE_UNITY;
  p.mode = MOTUS_MODE_LIVE;
  return p;
}

const char* motus_status_str(int status) {
  switch (status) {
    case MOTUS_OK: return "ok";
    case MOTUS_NOT_READY: return "not ready";
    case MOTUS_ERR_INVALID_ARGUMENT: return "invalid argument";
    case MOTUS_ERR_BAD_INPUT: return "bad input";
    case MOTUS_ERR_RUNTIME: return "runtime failure";
    case MOTUS_ERR_OUT_OF_MEMORY: return "out of memory";
    case MOTUS_ERR_UNAVAILABLE: return "unavailable in this build";
    case MOTUS_ERR_INTERNAL: return "internal error";
    case MOTUS_ERR_AUDIO_DROPPED: return "audio dropped (input queue full)";
    default: return "unknown status";
  }
}

int motus_create(const char* model_path, const motus_params* params, motus_context** out) {
  ErrorSlot& err = motus::capi::thread_create_error();
  err.clear();
  if (!out) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_create: out is NULL");
  *out = nullptr;
  if (!model_path) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_create: model_path is NULL");
  const motus_params p = params ? *params : motus_default_params();
  if (p.threads < 0) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_create: threads must be >= 0");
  if (p.sampler_steps < 0 || p.sampler_steps > 1000)
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT,
                "motus_create: sampler_steps " + std::to_string(p.sampler_steps) + " outside 0..1000 (0 = the default)");
  if (std::isnan(p.guidance) || p.guidance > motus::Pipeline::kMaxGuidance)
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_create: guidance must be 0..20 (or < 0 for the model's)");
  if (p.threads > 1024) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_create: threads must be 0..1024");
  // A C host may store any int in an enum field; reading a C++ enum outside its values is
  // undefined, so the fields are checked as the ints they are.
  const int space = enum_as_int(p.space), mode = enum_as_int(p.mode);
  if (space != MOTUS_SPACE_UNITY && space != MOTUS_SPACE_CANONICAL)
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_create: unknown space " + std::to_string(space));
  if (mode != MOTUS_MODE_LIVE && mode != MOTUS_MODE_OFFLINE)
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_create: unknown mode " + std::to_string(mode));
  return guarded(err, [&] {
    auto ctx = std::make_unique<motus_context>();
    ctx->space = p.space;
    motus::PipelineOptions o;
    o.mode = p.mode == MOTUS_MODE_OFFLINE ? motus::PipelineMode::kOffline : motus::PipelineMode::kLive;
    o.model_path = model_path;
    o.threads = p.threads;
    o.sampler.steps = p.sampler_steps > 0 ? p.sampler_steps : motus::default_steps(o.mode);
    o.emotion = p.emotion;
    o.identity = p.identity;
    o.seed = p.seed;
    o.guard_audio = true;  // a host's NaN is silence, never a failed stream
    // Offline poses wait for the host however many there are (feed everything, then poll).
    if (o.mode == motus::PipelineMode::kOffline) o.pose_queue = std::numeric_limits<size_t>::max();
    auto model = motus::load_model_shared(model_path);
    // "< 0 = the model's default" (motus.h): the weight the model was trained to sample with.
    o.sampler.guidance = p.guidance >= 0 ? p.guidance : model->config().guidance;
    try {
      ctx->pipeline = std::make_unique<motus::Pipeline>(model, o);
    } catch (const motus::InputError& e) {
      // The model file loaded, so what the pipeline refuses is a parameter (a style id).
      throw std::invalid_argument(e.what());
    }
    // The warm-up window runs here, not in the host's first (real-time) feed.
    if (o.mode == motus::PipelineMode::kLive) ctx->pipeline->start();
    *out = ctx.release();
    return MOTUS_OK;
  });
}

void motus_destroy(motus_context* ctx) {
  // A destructor that throws has nowhere to report: swallow, the memory is released anyway.
  try {
    delete ctx;
  } catch (...) {
  }
}

int motus_feed_audio(motus_context* ctx, const float* samples, size_t count, int sample_rate) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (!samples && count > 0) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "motus_feed_audio: samples is NULL");
  if (sample_rate < 8000 || sample_rate > 192000)
    return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT,
                "motus_feed_audio: sample rate " + std::to_string(sample_rate) + " outside 8000..192000");
  int expected = 0;
  if (!ctx->sample_rate.compare_exchange_strong(expected, sample_rate) && expected != sample_rate)
    return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT,
                "motus_feed_audio: sample rate changed from " + std::to_string(expected) + " to " +
                    std::to_string(sample_rate));
  if (const int st = stream_failed(ctx)) return st;
  if (count == 0) return MOTUS_OK;
  return guarded(ctx->error, [&] {
    const uint64_t before = static_cast<uint64_t>(ctx->pipeline->stats().audio_dropped);
    if (ctx->pipeline->feed_audio(samples, count, sample_rate)) return static_cast<int>(MOTUS_OK);
    const uint64_t total = static_cast<uint64_t>(ctx->pipeline->stats().audio_dropped);
    return fail(ctx->error, MOTUS_ERR_AUDIO_DROPPED,
                "motus_feed_audio: the live input queue (" + std::to_string(MOTUS_LIVE_INPUT_SECONDS) +
                    " s of audio) is full: " + std::to_string(total - before) + " samples dropped, " +
                    std::to_string(total) + " in all; feed in real time, or use MOTUS_MODE_OFFLINE for files");
  });
}

int motus_finish(motus_context* ctx) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (const int st = stream_failed(ctx)) return st;
  return guarded(ctx->error, [&] {
    ctx->pipeline->finish();
    return stream_failed(ctx);
  });
}

int motus_poll_pose(motus_context* ctx, double now, motus_pose* out) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (!out) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "motus_poll_pose: out is NULL");
  if (std::isnan(now)) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "motus_poll_pose: now is NaN");
  return guarded(ctx->error, [&] {
    std::lock_guard<std::mutex> lock(ctx->poll_mu);
    if (!ctx->has_held) ctx->has_held = ctx->pipeline->poll_pose(ctx->held);
    // The poses made before a failure still come out; then the failure is reported.
    if (!ctx->has_held) {
      if (const int st = stream_failed(ctx)) return st;
      return static_cast<int>(MOTUS_NOT_READY);
    }
    if (now >= 0 && ctx->held.time > now) return static_cast<int>(MOTUS_NOT_READY);
    write_pose(ctx->held, ctx->space, out);
    ctx->has_held = false;
    ctx->poses_out.fetch_add(1, std::memory_order_relaxed);
    return static_cast<int>(MOTUS_OK);
  });
}

int motus_set_style(motus_context* ctx, int emotion, int identity) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  return guarded_argument(ctx->error, [&] {
    ctx->pipeline->set_style(emotion, identity);
    return MOTUS_OK;
  });
}

int motus_set_guidance(motus_context* ctx, float guidance) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  return guarded_argument(ctx->error, [&] {
    ctx->pipeline->set_guidance(guidance);
    return MOTUS_OK;
  });
}

int motus_get_guidance(motus_context* ctx, float* out) {
  return get_float(ctx, out, "motus_get_guidance", [&] { return ctx->pipeline->guidance(); });
}

int motus_set_smoothing(motus_context* ctx, float cutoff_hz) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  return guarded_argument(ctx->error, [&] {
    ctx->pipeline->set_smoothing(cutoff_hz);
    return MOTUS_OK;
  });
}

int motus_get_smoothing(motus_context* ctx, float* out) {
  return get_float(ctx, out, "motus_get_smoothing", [&] { return ctx->pipeline->smoothing(); });
}

static int style_index(motus_context* ctx, const char* name, bool emotion) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (!name) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "style name is NULL");
  return guarded_argument(ctx->error, [&] {
    return emotion ? ctx->pipeline->emotion_index(name) : ctx->pipeline->identity_index(name);
  });
}

int motus_emotion_index(motus_context* ctx, const char* name) { return style_index(ctx, name, true); }
int motus_identity_index(motus_context* ctx, const char* name) { return style_index(ctx, name, false); }

int motus_get_stats(motus_context* ctx, motus_stats* out) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (!out) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "motus_get_stats: out is NULL");
  return guarded(ctx->error, [&] {
    const motus::PipelineStats s = ctx->pipeline->stats();
    out->latency_ms = s.latency.p95_ms;
    out->median_latency_ms = s.latency.p50_ms;
    out->deadline_misses = static_cast<uint64_t>(s.deadline_misses);
    out->poses_out = ctx->poses_out.load();
    out->audio_dropped = static_cast<uint64_t>(s.audio_dropped);
    out->audio_nonfinite = static_cast<uint64_t>(s.audio_nonfinite);
    out->audio_clipped = static_cast<uint64_t>(s.audio_clipped);
    out->poses_dropped = static_cast<uint64_t>(s.poses_dropped);
    return MOTUS_OK;
  });
}

const char* motus_bone_name(int bone) {
  try {
    const auto& s = motus::canonical_skeleton();
    return bone >= 0 && bone < s.size() ? s.bones[bone].name.c_str() : nullptr;
  } catch (...) {
    return nullptr;
  }
}

int motus_bone_parent(int bone) {
  try {
    const auto& s = motus::canonical_skeleton();
    return bone >= 0 && bone < s.size() ? s.bones[bone].parent : -1;
  } catch (...) {
    return -1;
  }
}

const char* motus_last_error(const motus_context* ctx) {
  try {
    return ctx ? ctx->error.get() : motus::capi::thread_create_error().get();
  } catch (...) {
    return "";
  }
}

}  // extern "C"
