// extern "C" edge of libmotus: argument checks, exception capture, and the translation between
// the runtime's C++ types and include/motus.h's plain structs. No logic of its own. A
// motus_model is a shared_ptr to the loaded Model (its packed weights live in it, shared by
// every stream); a motus_stream holds one more reference and its own Pipeline.
#include <atomic>
#include <cmath>

#include <glm/gtc/quaternion.hpp>
#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <filesystem>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <string>

#include "apps/plugin/motus_c_bridge.h"
#include "apps/plugin/motus_c_errors.h"
#include "apps/plugin/motus_c_log.h"
#include "include/motus.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/model/sampler_limits.h"
#include "runtime/model/sampler_resolve.h"
#include "runtime/retrieval/exemplar_retriever.h"
#include "runtime/motion/skeleton.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/scheduler_model.h"

static_assert(MOTUS_BONE_COUNT == motus::kCanonicalBones, "motus.h bone count out of date");
static_assert(MOTUS_EXPRESSION_COUNT == motus::kFacePresets, "motus.h expression count out of date");
static_assert(MOTUS_LOOK_COUNT == motus::kLookDirs, "motus.h look count out of date");

using motus::capi::ErrorSlot;
using motus::capi::guarded;

struct motus_model {
  std::shared_ptr<const motus::Model> model;
};

motus_model* motus::capi::wrap_model(std::shared_ptr<const motus::Model> model) {
  return new motus_model{std::move(model)};
}

struct motus_stream {
  std::shared_ptr<const motus::Model> model;  // keeps the model alive past motus_model_free
  std::unique_ptr<motus::Pipeline> pipeline;
  motus_space space = MOTUS_SPACE_UNITY;
  ErrorSlot error;
  std::atomic<int> sample_rate{0};
  std::atomic<uint64_t> poses_out{0};
  // poll_pose(now) may look at a pose that is not due yet: it waits here for the next poll.
  std::mutex poll_mu;
  motus::TimedPose held;
  bool has_held = false;
  motus::FaceWeights last_face;  // of the pose last handed out (motus_stream_get_gaze), under poll_mu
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
  for (int i = 0; i < MOTUS_EXPRESSION_COUNT; ++i) out->expressions[i] = tp.face.w[static_cast<size_t>(i)];
}

template <class E>
int enum_as_int(const E& e) {
  static_assert(sizeof(E) == sizeof(int));
  int v;
  std::memcpy(&v, &e, sizeof v);
  return v;
}

// A stream whose library thread failed has ended; every later call says why (motus.h).
int stream_failed(motus_stream* ctx) {
  if (!ctx->pipeline->failed()) return MOTUS_OK;  // one atomic load: the feed path's check
  return fail(ctx->error, MOTUS_ERR_RUNTIME, "stream stopped: " + ctx->pipeline->error());
}

// The getters' shared checks: a context, an output pointer, then *out = get().
template <class Get>
int get_float(motus_stream* ctx, float* out, const char* fn, Get&& get) {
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
  p.size = sizeof p;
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

int motus_log_set(motus_log_fn fn, void* user, int min_level) {
  try {
    return motus::capi::set_log(fn, user, min_level);
  } catch (...) {
    return MOTUS_ERR_INTERNAL;
  }
}

int motus_model_load(const char* path, motus_model** out) {
  ErrorSlot& err = motus::capi::thread_create_error();
  err.clear();
  if (!out) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_model_load: out is NULL");
  *out = nullptr;
  if (!path) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_model_load: path is NULL");
  return guarded(err, [&] {
    motus::capi::install_log_sink();
    auto m = std::make_unique<motus_model>();
    m->model = motus::load_model_shared(path);
    m->model->graph();  // pack the weights now, not in the first stream's first window
    *out = m.release();
    return MOTUS_OK;
  });
}

void motus_model_free(motus_model* model) {
  try {
    delete model;
  } catch (...) {
  }
}

int motus_model_info_get(const motus_model* model, motus_model_info* info) {
  ErrorSlot& err = motus::capi::thread_create_error();
  if (!model || !info) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_model_info_get: NULL argument");
  if (info->size < sizeof(size_t))
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_model_info_get: info->size is not set (sizeof(motus_model_info))");
  const motus::ModelConfig& c = model->model->config();
  motus_model_info v{};
  v.size = info->size;
  v.offline_steps = c.offline_steps;
  v.live_steps = c.live_steps;
  v.offline_guidance = c.default_guidance(false);
  v.live_guidance = c.default_guidance(true);
  v.smooth_hz = c.smooth_hz;
  v.emotions = static_cast<int>(c.emotions.size());
  v.identities = static_cast<int>(c.identities.size());
  v.fps = c.fps;
  v.live_smooth_hz = c.default_smooth(true);
  std::memcpy(info, &v, std::min(info->size, sizeof v));
  return MOTUS_OK;
}

static int model_style_index(const motus_model* model, const char* name, bool emotion) {
  ErrorSlot& err = motus::capi::thread_create_error();
  err.clear();
  if (!model || !name) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "style lookup: NULL argument");
  return guarded(err, emotion ? "motus_model_emotion_index" : "motus_model_identity_index", [&] {
    const motus::ModelConfig& c = model->model->config();
    return motus::resolve_style_name(emotion ? c.emotions : c.identities, name, "name");
  });
}

int motus_model_emotion_index(const motus_model* model, const char* name) { return model_style_index(model, name, true); }
int motus_model_identity_index(const motus_model* model, const char* name) { return model_style_index(model, name, false); }

namespace {
// motus_params.library: given, else $MOTUS_LIBRARY, else the shipped layout beside the model
// (assets/models/X.safetensors -> assets/library/beat2.safetensors).
std::string library_path(const char* given, const std::string& model_path) {
  if (given && *given) return given;
  if (const char* env = std::getenv("MOTUS_LIBRARY"); env && *env) return env;
  const size_t slash = model_path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : model_path.substr(0, slash);
  return dir + "/../library/beat2.safetensors";
}
}  // namespace

int motus_stream_create(motus_model* model, const motus_params* params, motus_stream** out) {
  ErrorSlot& err = motus::capi::thread_create_error();
  err.clear();
  if (!out) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_create: out is NULL");
  *out = nullptr;
  if (!model) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_create: model is NULL");
  motus_params p = motus_default_params();
  if (params) {
    // A host built against an older header passes a shorter struct: its fields, then defaults.
    if (params->size < sizeof(size_t) || params->size > 4096)
      return fail(err, MOTUS_ERR_INVALID_ARGUMENT,
                  "motus_stream_create: params->size is " + std::to_string(params->size) +
                      " (start from motus_default_params())");
    std::memcpy(&p, params, std::min(params->size, sizeof p));
    p.size = sizeof p;
  }
  if (p.threads < 0) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_create: threads must be >= 0");
  if (p.sampler_steps < 0 || p.sampler_steps > motus::kMaxSteps)
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT,
                "motus_stream_create: sampler_steps " + std::to_string(p.sampler_steps) + " outside 0.." +
                    std::to_string(motus::kMaxSteps) + " (0 = the model's default)");
  if (std::isnan(p.guidance) || p.guidance > motus::kMaxGuidance)
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT,
                "motus_stream_create: guidance must be 0.." + std::to_string(static_cast<int>(motus::kMaxGuidance)) +
                    " (or < 0 for the model's)");
  if (p.threads > 1024) return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_create: threads must be 0..1024");
  // A C host may store any int in an enum field; reading a C++ enum outside its values is
  // undefined, so the fields are checked as the ints they are.
  const int space = enum_as_int(p.space), mode = enum_as_int(p.mode);
  if (space != MOTUS_SPACE_UNITY && space != MOTUS_SPACE_CANONICAL)
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_create: unknown space " + std::to_string(space));
  if (mode != MOTUS_MODE_LIVE && mode != MOTUS_MODE_OFFLINE)
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_create: unknown mode " + std::to_string(mode));
  const int retrieval = enum_as_int(p.retrieval);
  if (retrieval < MOTUS_RETRIEVAL_DEFAULT || retrieval > MOTUS_RETRIEVAL_INIT)
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_create: unknown retrieval " + std::to_string(retrieval));
  if (!(p.retrieval_strength >= 0.0f && p.retrieval_strength <= motus::kMaxRetrievalStrength))
    return fail(err, MOTUS_ERR_INVALID_ARGUMENT,
                "motus_stream_create: retrieval_strength must be 0..1 (0 = the model's default)");
  return guarded(err, "motus_stream_create", [&] {
    motus::capi::install_log_sink();
    auto ctx = std::make_unique<motus_stream>();
    ctx->model = model->model;
    ctx->space = p.space;
    motus::PipelineOptions o;
    o.mode = p.mode == MOTUS_MODE_OFFLINE ? motus::PipelineMode::kOffline : motus::PipelineMode::kLive;
    o.model_path = ctx->model->path();
    o.threads = p.threads;
    if (p.sampler_steps > 0) o.sampler.steps = p.sampler_steps;  // 0: the model's default for the mode (motus.h)
    o.emotion = p.emotion;
    o.identity = p.identity;
    o.seed = p.seed;
    o.guard_audio = true;  // a host's NaN is silence, never a failed stream
    // Offline poses wait for the host however many there are (feed everything, then poll).
    if (o.mode == motus::PipelineMode::kOffline) o.pose_queue = std::numeric_limits<size_t>::max();
    if (p.guidance >= 0) o.sampler.guidance = p.guidance;  // < 0: the model's default for the mode (motus.h)
    // The header's enum order is Off, Inpaint, Guide, Init after DEFAULT (0 = the model's).
    if (retrieval != MOTUS_RETRIEVAL_DEFAULT) o.sampler.retrieval = static_cast<motus::Retrieval>(retrieval - 1);
    if (p.retrieval_strength > 0) o.sampler.retrieval_strength = p.retrieval_strength;
    const motus::ModelConfig& cfg = ctx->model->config();
    const bool live = o.mode == motus::PipelineMode::kLive;
    std::error_code fs_ec;
    if (p.library && *p.library && !std::filesystem::is_regular_file(p.library, fs_ec))  // named outright: it must exist
      throw motus::InputError(p.library, "no such motion library file");
    if (motus::resolve_sampler(&cfg, live, o.sampler).retrieval != motus::Retrieval::Off)
      o.exemplars = motus::make_exemplars(cfg, live, o.sampler, library_path(p.library, o.model_path), o.identity);
    ctx->pipeline = std::make_unique<motus::Pipeline>(ctx->model, o);
    // The warm-up window runs here, not in the host's first (real-time) feed.
    if (o.mode == motus::PipelineMode::kLive) ctx->pipeline->start();
    *out = ctx.release();
    return MOTUS_OK;
  });
}

void motus_stream_free(motus_stream* ctx) {
  // A destructor that throws has nowhere to report: swallow, the memory is released anyway.
  try {
    delete ctx;
  } catch (...) {
  }
}

int motus_stream_feed_audio(motus_stream* ctx, const float* samples, size_t count, int sample_rate) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (!samples && count > 0) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_feed_audio: samples is NULL");
  if (sample_rate < 8000 || sample_rate > 192000)
    return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT,
                "motus_stream_feed_audio: sample rate " + std::to_string(sample_rate) + " outside 8000..192000");
  int expected = 0;
  if (!ctx->sample_rate.compare_exchange_strong(expected, sample_rate) && expected != sample_rate)
    return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT,
                "motus_stream_feed_audio: sample rate changed from " + std::to_string(expected) + " to " +
                    std::to_string(sample_rate));
  if (const int st = stream_failed(ctx)) return st;
  if (count == 0) return MOTUS_OK;
  // No lock and no string from here on: the drop counts are atomics, and the slot words a drop
  // only when motus_last_error asks.
  return guarded(ctx->error, [&] {
    const uint64_t before = ctx->pipeline->audio_dropped();
    if (ctx->pipeline->feed_audio(samples, count, sample_rate)) return static_cast<int>(MOTUS_OK);
    const uint64_t total = ctx->pipeline->audio_dropped();
    ctx->error.set_dropped(total - before, total);
    return static_cast<int>(MOTUS_ERR_AUDIO_DROPPED);
  });
}

int motus_stream_finish(motus_stream* ctx) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (const int st = stream_failed(ctx)) return st;
  return guarded(ctx->error, [&] {
    ctx->pipeline->finish();
    return stream_failed(ctx);
  });
}

int motus_stream_poll_pose(motus_stream* ctx, double now, motus_pose* out) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (!out) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_poll_pose: out is NULL");
  if (std::isnan(now)) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_poll_pose: now is NaN");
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
    ctx->last_face = ctx->held.face;
    ctx->has_held = false;
    ctx->poses_out.fetch_add(1, std::memory_order_relaxed);
    return static_cast<int>(MOTUS_OK);
  });
}

int motus_stream_get_gaze(motus_stream* ctx, motus_gaze* out) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (!out) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_get_gaze: out is NULL");
  if (out->size == 0 || out->size > sizeof(motus_gaze))
    return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_get_gaze: out->size must be sizeof(motus_gaze)");
  return guarded(ctx->error, [&] {
    motus_gaze g{};
    g.size = out->size;
    motus::FaceWeights f;
    {
      std::lock_guard<std::mutex> lock(ctx->poll_mu);
      f = ctx->last_face;
    }
    if (f.valid) {
      g.yaw_deg = f.gaze_yaw;
      g.pitch_deg = f.gaze_pitch;
      const auto w = motus::look_weights(f);
      for (int i = 0; i < MOTUS_LOOK_COUNT; ++i) g.look[i] = w[static_cast<size_t>(i)];
      const float sx = ctx->space == MOTUS_SPACE_UNITY ? -1.0f : 1.0f;
      for (bool left : {true, false}) {
        float yaw = 0, pitch = 0;
        motus::eye_angles(f, left, motus::LookRanges::bones(), yaw, pitch);
        const glm::quat q = glm::angleAxis(glm::radians(yaw), glm::vec3(0, 1, 0)) *
                            glm::angleAxis(glm::radians(-pitch), glm::vec3(1, 0, 0));
        float* e = left ? g.left_eye : g.right_eye;
        e[0] = q.x, e[1] = sx * q.y, e[2] = sx * q.z, e[3] = q.w;
      }
    } else {
      g.left_eye[3] = g.right_eye[3] = 1.0f;
    }
    std::memcpy(out, &g, out->size);
    return MOTUS_OK;
  });
}

int motus_stream_set_style(motus_stream* ctx, int emotion, int identity) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  return guarded(ctx->error, "motus_stream_set_style", [&] {
    ctx->pipeline->set_style(emotion, identity);
    return MOTUS_OK;
  });
}

int motus_stream_set_guidance(motus_stream* ctx, float guidance) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  return guarded(ctx->error, "motus_stream_set_guidance", [&] {
    ctx->pipeline->set_guidance(guidance);
    return MOTUS_OK;
  });
}

int motus_stream_get_guidance(motus_stream* ctx, float* out) {
  return get_float(ctx, out, "motus_stream_get_guidance", [&] { return ctx->pipeline->guidance(); });
}

int motus_stream_set_smoothing(motus_stream* ctx, float cutoff_hz) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  return guarded(ctx->error, "motus_stream_set_smoothing", [&] {
    ctx->pipeline->set_smoothing(cutoff_hz);
    return MOTUS_OK;
  });
}

int motus_stream_get_smoothing(motus_stream* ctx, float* out) {
  return get_float(ctx, out, "motus_stream_get_smoothing", [&] { return ctx->pipeline->smoothing(); });
}

int motus_stream_get_stats(motus_stream* ctx, motus_stats* out) {
  if (!ctx) return MOTUS_ERR_INVALID_ARGUMENT;
  ctx->error.clear();
  if (!out) return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT, "motus_stream_get_stats: out is NULL");
  const size_t size = out->size;
  if (size < sizeof(size_t) || size > 4096)
    return fail(ctx->error, MOTUS_ERR_INVALID_ARGUMENT,
                "motus_stream_get_stats: out->size is " + std::to_string(size) + " (set it to sizeof(motus_stats))");
  return guarded(ctx->error, [&] {
    const motus::PipelineStats s = ctx->pipeline->stats();
    motus_stats v{};
    v.size = sizeof v;
    v.latency_ms = s.latency.p95_ms;
    v.median_latency_ms = s.latency.p50_ms;
    v.deadline_misses = static_cast<uint64_t>(s.deadline_misses);
    v.poses_out = ctx->poses_out.load();
    v.audio_dropped = static_cast<uint64_t>(s.audio_dropped);
    v.audio_nonfinite = static_cast<uint64_t>(s.audio_nonfinite);
    v.audio_clipped = static_cast<uint64_t>(s.audio_clipped);
    v.poses_dropped = static_cast<uint64_t>(s.poses_dropped);
    v.sampler_steps = s.sampler_steps;
    v.guidance = s.guidance;
    v.window_ms = s.window_ms.p50_ms;
    v.window_budget_ms = s.window_budget * 1e3;
    std::memcpy(out, &v, std::min(size, sizeof v));
    out->size = size;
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

const char* motus_expression_name(int i) {
  return i >= 0 && i < MOTUS_EXPRESSION_COUNT ? motus::kFacePresetNames[static_cast<size_t>(i)] : nullptr;
}
const char* motus_expression_name_vrm1(int i) {
  return i >= 0 && i < MOTUS_EXPRESSION_COUNT ? motus::kFacePresetNamesVrm1[static_cast<size_t>(i)] : nullptr;
}

const char* motus_look_name(int i) {
  return i >= 0 && i < MOTUS_LOOK_COUNT ? motus::kLookNames[static_cast<size_t>(i)] : nullptr;
}
const char* motus_look_name_vrm1(int i) {
  return i >= 0 && i < MOTUS_LOOK_COUNT ? motus::kLookNamesVrm1[static_cast<size_t>(i)] : nullptr;
}

const char* motus_stream_last_error(const motus_stream* stream) {
  try {
    return stream ? stream->error.get() : "";
  } catch (...) {
    return "";
  }
}

const char* motus_last_error(const motus_stream* stream) {
  try {
    return stream ? stream->error.get() : motus::capi::thread_create_error().get();
  } catch (...) {
    return "";
  }
}

}  // extern "C"
