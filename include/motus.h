/* motus: speech in, body gestures out. The one public C header of libmotus.
 *
 * Two objects with named lifetimes:
 *  - motus_model: the shared, read-only part (the weights file, its config, the weights repacked
 *    for this CPU's kernels). Load it once; any number of streams use it at the same time, and N
 *    streams cost one copy of the weights. motus_model_free drops the caller's reference: streams
 *    still running keep the model alive, and the last one to go frees it.
 *  - motus_stream: one speech stream. The host feeds audio (any sample rate, mono float) from one
 *    thread and polls timestamped poses from another; both are safe to call concurrently.
 * Every function returns a motus_status (MOTUS_OK = 0, negative = error); no exception or signal
 * ever crosses this boundary, from the calls or from the library's own threads. After an error,
 * motus_stream_last_error(stream) says what went wrong in one line (motus_last_error(NULL) for a
 * failed load or create); a call that succeeds clears it. The library's log lines go to stderr
 * unless the host takes them with motus_log_set.
 *
 * Two modes (motus_params.mode):
 *  - MOTUS_MODE_LIVE (default): a microphone-style stream. motus_stream_create starts the
 *    stream's threads and runs the warm-up window, so motus_stream_feed_audio only copies into an
 *    input queue of MOTUS_LIVE_INPUT_SECONDS of audio and returns at once; poses come out at
 *    30 Hz, a playout delay behind the audio (measured at create, raised if the model's windows
 *    land late, eased back when they stop). Feed at most in real time: what does not fit
 *    in the queue is dropped, counted (motus_stats.audio_dropped) and reported by
 *    MOTUS_ERR_AUDIO_DROPPED from that call. Non-finite samples become silence and are counted.
 *  - MOTUS_MODE_OFFLINE: for files. motus_stream_feed_audio generates the motion the new audio
 *    completes on the calling thread (it blocks while the model runs); after motus_stream_finish
 *    every pose is waiting for motus_stream_poll_pose. The motion is the same as `motus render`
 *    gives for the same audio, style, seed and steps. Poses are kept until polled: poll while
 *    feeding to keep memory flat on long files (about 1 KB a pose, 30 poses a second).
 * If a library thread fails (it should not: a bug), the stream ends, and the next call returns
 * MOTUS_ERR_RUNTIME with the reason in motus_stream_last_error.
 *
 * Poses are on motus's canonical skeleton: MOTUS_BONE_COUNT bones named as Unity HumanBodyBones
 * (motus_bone_name), local rotations relative to a T-pose with identity rest rotations. Choose
 * the space with motus_params.space: MOTUS_SPACE_UNITY gives Unity's left-handed coordinates
 * ready to assign to a humanoid's normalised bones, MOTUS_SPACE_CANONICAL the right-handed ones
 * (Y up, facing +Z, metres).
 *
 * Structs the host passes in or out start with `size` (set by motus_default_params, or
 * `sizeof` by the host for motus_stats / motus_model_info): the library reads and writes only
 * that many bytes, so a host built against an older header keeps working with a newer library.
 *
 * 0.3 renamed the calls after the two objects; the 0.2 names (motus_create, motus_feed_audio,
 * ..., motus_context), kept for one release, are gone. docs/plugin.md lists the ABI changes.
 */
#ifndef MOTUS_H
#define MOTUS_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#  if defined(MOTUS_BUILD_SHARED)
#    define MOTUS_API __declspec(dllexport)
#  else
#    define MOTUS_API __declspec(dllimport)
#  endif
#else
#  define MOTUS_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

#define MOTUS_VERSION_MAJOR 0
#define MOTUS_VERSION_MINOR 5
#define MOTUS_BONE_COUNT 52
/* Expression weights with each pose: the VRM presets A, I, U, E, O (lip sync), Blink, Joy, Angry,
 * Sorrow, Fun (motus_expression_name); since 0.3. */
#define MOTUS_EXPRESSION_COUNT 10
/* The eyes' look directions (motus_gaze.look, motus_look_name): LookUp, LookDown, LookLeft,
 * LookRight; added after 0.4.0 (new calls, no ABI change). */
#define MOTUS_LOOK_COUNT 4
/* Live mode's input queue holds this much audio (at any input rate). */
#define MOTUS_LIVE_INPUT_SECONDS 8

typedef enum motus_status {
  MOTUS_OK = 0,
  MOTUS_NOT_READY = 1,              /* not an error: no pose is due yet, poll again later */
  MOTUS_ERR_INVALID_ARGUMENT = -1,  /* a null pointer, a count or rate out of range */
  MOTUS_ERR_BAD_INPUT = -2,         /* the model file (or other input) is missing or malformed */
  MOTUS_ERR_RUNTIME = -3,           /* the machine failed: threads, memory maps, devices */
  MOTUS_ERR_OUT_OF_MEMORY = -4,
  MOTUS_ERR_UNAVAILABLE = -5,       /* this build lacks the feature */
  MOTUS_ERR_INTERNAL = -6,          /* a bug in motus: please report the message */
  MOTUS_ERR_AUDIO_DROPPED = -7      /* live: the input queue was full, some of this call's samples
                                       were dropped (fed faster than real time?); the stream goes on */
} motus_status;

typedef enum motus_mode {
  MOTUS_MODE_LIVE = 0,    /* real-time stream: non-blocking feed, poses at 30 Hz */
  MOTUS_MODE_OFFLINE = 1  /* files: feed blocks while generating; the motion of `motus render` */
} motus_mode;

typedef enum motus_space {
  MOTUS_SPACE_UNITY = 0,      /* left-handed, Y up, facing +Z, metres */
  MOTUS_SPACE_CANONICAL = 1   /* right-handed, Y up, facing +Z, metres */
} motus_space;

/* Retrieval-augmented sampling (since 0.5; docs/retrieval.md): how retrieved real capture of the
 * stream's identity enters the model's sampling. DEFAULT (0) = the model file's (off for the
 * shipped model). */
typedef enum motus_retrieval {
  MOTUS_RETRIEVAL_DEFAULT = 0,
  MOTUS_RETRIEVAL_OFF = 1,
  MOTUS_RETRIEVAL_INPAINT = 2,  /* a soft clamp of the noisy motion toward the capture */
  MOTUS_RETRIEVAL_GUIDE = 3,    /* the model's estimate pulled toward it, fading over the steps */
  MOTUS_RETRIEVAL_INIT = 4      /* sampling starts part-way, from the noised capture */
} motus_retrieval;

typedef struct motus_model motus_model;   /* opaque: shared, read-only */
typedef struct motus_stream motus_stream; /* opaque: one speech stream */

typedef struct motus_params {
  size_t size;          /* sizeof(motus_params), set by motus_default_params; since 0.3 */
  int threads;          /* CPU worker threads for the model; 0 = all cores offline, one live */
  int sampler_steps;    /* diffusion steps per window, 1..1000; 0 = the model file's default for
                           the mode (motus_model_info; 8 live, 8 offline for the shipped model) */
  float guidance;       /* classifier-free guidance weight, 0..20; < 0 = the model's default for
                           the mode */
  int emotion;          /* initial emotion id (see motus_model_emotion_index) */
  int identity;         /* initial speaker identity id (see motus_model_identity_index) */
  uint64_t seed;        /* sampler seed; the same audio and seed give the same motion */
  motus_space space;    /* coordinate space of polled poses */
  motus_mode mode;      /* live (default) or offline; since 0.2 */
  /* since 0.5, appended (motus_default_params returns the larger struct;
     motus_stream_create still reads an older host's smaller size, these then at their defaults) */
  motus_retrieval retrieval;  /* MOTUS_RETRIEVAL_DEFAULT = the model's default (inpaint for the shipped model;
                                 off when it has none, and off where the library cannot serve it) */
  float retrieval_strength;   /* 0..1; 0 = the model's default (0.5 when it has none) */
  const char* library;        /* motion library (.safetensors) for retrieval; NULL = $MOTUS_LIBRARY, else
                                 the shipped one (../library/beat2.safetensors from the model file's
                                 folder). Read only when retrieval resolves to anything but off. */
} motus_params;

typedef struct motus_pose {
  double time;                              /* seconds of stream time (audio fed so far) */
  float root_position[3];                   /* Hips position, metres */
  float rotations[MOTUS_BONE_COUNT][4];     /* local rotations, quaternion x, y, z, w */
  /* since 0.3: 0..1 each. The mouth follows the newest speech (live: it does not wait for the
   * body's playout delay, so it is in time with the voice the host plays), blinking runs on its
   * own, the emotion preset follows motus_stream_set_style. */
  float expressions[MOTUS_EXPRESSION_COUNT];
} motus_pose;

typedef struct motus_stats {
  size_t size;              /* the host sets sizeof(motus_stats); since 0.3 */
  double latency_ms;        /* speech captured -> its pose published, 95th percentile */
  double median_latency_ms; /* the same, median */
  uint64_t deadline_misses; /* windows finished after their poses were due */
  uint64_t poses_out;       /* poses handed out by motus_stream_poll_pose */
  uint64_t audio_dropped;   /* samples dropped because the input queue was full */
  /* since 0.2 */
  uint64_t audio_nonfinite; /* NaN / Inf samples, treated as silence */
  uint64_t audio_clipped;   /* samples beyond +-10000 (full scale is 1), clamped */
  uint64_t poses_dropped;   /* live: poses dropped because nobody polled (256 are kept) */
  /* since 0.3 */
  int sampler_steps;        /* the diffusion steps in use (the model's default when 0 was given) */
  float guidance;           /* the guidance weight in use */
  /* since 0.4; live streams (0 offline) */
  double window_ms;         /* the model's time per window, median */
  double window_budget_ms;  /* the time between windows: a model whose windows take longer than this
                             * cannot keep up on this machine, and every window misses (the log says
                             * so at create, with a window length that fits) */
} motus_stats;

/* Added after 0.4.0 (a new call, no ABI change): where the eyes of the pose that
 * motus_stream_poll_pose returned last look (they mostly meet the camera, with saccades, glances away at pauses, and turn against the head to keep their
 * target: docs/face.md). Use the form the avatar's LookAt takes: yaw/pitch (VRM's LookAt input,
 * for the host's own range maps), the Look* expression weights, or eye bone rotations; the last
 * two with VRM 1.0's default ranges (a 90 degree look = weight 1, or 10 degrees of eye bone). */
typedef struct motus_gaze {
  size_t size;                   /* the host sets sizeof(motus_gaze) */
  float yaw_deg;                 /* the look relative to the head: + toward the avatar's left */
  float pitch_deg;               /* + up */
  float look[MOTUS_LOOK_COUNT];  /* LookUp, LookDown, LookLeft, LookRight weights, 0..1 */
  float left_eye[4];             /* LeftEye / RightEye local rotations (x, y, z, w) relative to */
  float right_eye[4];            /* the rest, in the stream's space (motus_params.space) */
} motus_gaze;

typedef struct motus_model_info {
  size_t size;              /* the host sets sizeof(motus_model_info) */
  int offline_steps;        /* the file's default steps offline / live (what sampler_steps = 0 means) */
  int live_steps;
  float offline_guidance;   /* the file's default guidance weights (what guidance < 0 means) */
  float live_guidance;
  float smooth_hz;          /* the output low-pass an offline stream starts with, Hz (0 = none) */
  int emotions;             /* entries in its emotion / identity tables */
  int identities;
  int fps;                  /* pose rate (30) */
  float live_smooth_hz;     /* the low-pass a live stream starts with, Hz (0 = none); appended after 0.5.0 */
} motus_model_info;

typedef enum motus_log_level {
  MOTUS_LOG_DEBUG = 0,
  MOTUS_LOG_INFO = 1,
  MOTUS_LOG_WARN = 2,
  MOTUS_LOG_ERROR = 3,
  MOTUS_LOG_OFF = 4
} motus_log_level;

/* Receives one log line (no trailing newline) from any library thread; it must return quickly
 * and must not call back into motus. */
typedef void (*motus_log_fn)(int level, const char* message, void* user);

/* Defaults: size, threads 0, sampler_steps 0, guidance -1, emotion 0, identity 0, seed 0, Unity
 * space, live mode, retrieval DEFAULT, retrieval_strength 0, library NULL. Start from these, so fields added in later versions get their defaults. */
MOTUS_API motus_params motus_default_params(void);

/* A static, never-null description of a status ("invalid argument", ...). */
MOTUS_API const char* motus_status_str(int status);

/* Log lines at `min_level` and above go to `fn` (with `user`) instead of stderr; fn NULL restores
 * stderr; min_level MOTUS_LOG_OFF silences the library. Process-wide; thread-safe. */
MOTUS_API int motus_log_set(motus_log_fn fn, void* user, int min_level);

/* ---- model: shared, read-only ---- */

/* Loads a .safetensors file exported by motus_train and packs its weights for this CPU. On
 * failure *out is NULL and motus_last_error(NULL) holds the reason (the file and the problem). */
MOTUS_API int motus_model_load(const char* path, motus_model** out);
/* Drops the caller's reference (streams on it keep it alive); NULL is a no-op. */
MOTUS_API void motus_model_free(motus_model* model);
/* The file's defaults and table sizes; info->size must be set. */
MOTUS_API int motus_model_info_get(const motus_model* model, motus_model_info* info);
/* Looks up an emotion or identity by name in the model's tables ("neutral", "beat2_scott", or a
 * number as text); returns the id (>= 0) or a negative motus_status. */
MOTUS_API int motus_model_emotion_index(const motus_model* model, const char* name);
MOTUS_API int motus_model_identity_index(const motus_model* model, const char* name);

/* ---- stream: per-stream state ---- */

/* A stream on `model` (which it keeps alive). Live: starts the stream's threads and runs the
 * warm-up window here, so the first feed never waits for the model. On failure *out is NULL and
 * motus_last_error(NULL) holds the reason. */
MOTUS_API int motus_stream_create(motus_model* model, const motus_params* params, motus_stream** out);
/* Stops the threads and frees the stream; NULL is a no-op. No other call on it may be in flight. */
MOTUS_API void motus_stream_free(motus_stream* stream);

/* Queues `count` mono samples at `sample_rate` Hz (8000..192000; the rate must stay the same
 * for the whole stream). Live: only copies (other rates than 16 kHz are resampled on the
 * stream's thread), never waits for the model; MOTUS_ERR_AUDIO_DROPPED when the input queue
 * could not take them all. Offline: generates on this thread. */
MOTUS_API int motus_stream_feed_audio(motus_stream* stream, const float* samples, size_t count, int sample_rate);
/* Declares the end of the speech: the remaining audio is turned into poses. */
MOTUS_API int motus_stream_finish(motus_stream* stream);
/* Writes the next pose due at or before `now` seconds of stream time into *out and returns
 * MOTUS_OK; returns MOTUS_NOT_READY when none is. Pass now < 0 to take the next pose as soon as
 * it exists, whatever its time. */
MOTUS_API int motus_stream_poll_pose(motus_stream* stream, double now, motus_pose* out);

/* Changes the style from the next window on (cross-faded like any window seam). Ids out of
 * range are MOTUS_ERR_INVALID_ARGUMENT. */
MOTUS_API int motus_stream_set_style(motus_stream* stream, int emotion, int identity);
/* Changes the classifier-free guidance weight (0..20; larger follows the style and speech more
 * strongly, 1 = no unconditional pass) from the next window on (live). Out of range or NaN is
 * MOTUS_ERR_INVALID_ARGUMENT. motus_stream_get_guidance reads the weight in use. */
MOTUS_API int motus_stream_set_guidance(motus_stream* stream, float guidance);
MOTUS_API int motus_stream_get_guidance(motus_stream* stream, float* out);
/* Changes the low-pass on the output poses from the next pose on (live): cutoff in Hz, 0 = off,
 * below 15 (the 30 fps Nyquist limit); NaN or out of range is MOTUS_ERR_INVALID_ARGUMENT. The
 * default is the model's (4 Hz for the shipped one, which shakes without it); it runs ahead over
 * the window's lookahead frames, so it adds no lag. Turn it off when the host smooths the pose
 * itself. motus_stream_get_smoothing reads the cutoff in use. */
MOTUS_API int motus_stream_set_smoothing(motus_stream* stream, float cutoff_hz);
MOTUS_API int motus_stream_get_smoothing(motus_stream* stream, float* out);
/* The gaze of the pose the last successful motus_stream_poll_pose returned (all zero before the
 * first); out->size must be set. */
MOTUS_API int motus_stream_get_gaze(motus_stream* stream, motus_gaze* out);
/* out->size must be set (sizeof(motus_stats), or that of an older header's struct). */
MOTUS_API int motus_stream_get_stats(motus_stream* stream, motus_stats* out);
/* The last error on this stream; "" when its last call succeeded. Valid until its next call. */
MOTUS_API const char* motus_stream_last_error(const motus_stream* stream);

/* Unity HumanBodyBones name of pose bone `bone` (0..MOTUS_BONE_COUNT-1), NULL out of range. */
MOTUS_API const char* motus_bone_name(int bone);
/* Parent index of `bone`, -1 for the root (Hips) or out of range. */
MOTUS_API int motus_bone_parent(int bone);
/* VRM 0.x preset name of expression `i` ("A", ..., "Blink", "Joy", ...), NULL out of range;
 * motus_expression_name_vrm1 gives the VRM 1.0 name ("aa", ..., "blink", "happy", ...). */
MOTUS_API const char* motus_expression_name(int i);
MOTUS_API const char* motus_expression_name_vrm1(int i);
/* VRM 0.x name of look direction `i` (0..MOTUS_LOOK_COUNT-1: "LookUp", "LookDown", "LookLeft",
 * "LookRight"), NULL out of range; motus_look_name_vrm1 gives "lookUp", ... */
MOTUS_API const char* motus_look_name(int i);
MOTUS_API const char* motus_look_name_vrm1(int i);

/* The last error on this stream (as motus_stream_last_error), or for NULL that of the last failed
 * motus_model_load / motus_stream_create / motus_model_* call on this thread; "" when that call
 * succeeded. Valid until the next such call. */
MOTUS_API const char* motus_last_error(const motus_stream* stream);

#ifdef __cplusplus
}
#endif

#endif /* MOTUS_H */
