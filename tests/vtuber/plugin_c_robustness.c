/* The C boundary under input no microphone produces, as a host would send it (include/motus.h
 * only): a NaN in the speech (the stream goes on, the sample is counted as silence, the process
 * lives), audio fed much faster than real time (reported by status and counter, not dropped in
 * silence), the last error cleared by a successful call, and offline mode (everything fed at
 * once, every pose out). Runs on the tiny random-weight model in tests/data. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "motus.h"
#include "c_host.h"

static void sleep_ms(long ms) {
  struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
  nanosleep(&ts, NULL);
}

/* Polls until `want` poses came out or 3 s pass without one; checks each is finite. */
static long drain(motus_stream* ctx, long want) {
  long got = 0;
  motus_pose pose;
  for (int idle = 0; idle < 600 && got < want;) {
    const int st = motus_stream_poll_pose(ctx, -1.0, &pose);
    if (st == MOTUS_OK) {
      idle = 0;
      ++got;
      int finite = isfinite(pose.root_position[0]) && isfinite(pose.root_position[1]) && isfinite(pose.root_position[2]);
      for (int b = 0; b < MOTUS_BONE_COUNT; ++b)
        for (int c = 0; c < 4; ++c) finite = finite && isfinite(pose.rotations[b][c]);
      CHECK(finite);
    } else {
      CHECK(st == MOTUS_NOT_READY);
      sleep_ms(5);
      ++idle;
    }
  }
  return got;
}

static motus_stream* create(const char* model, motus_mode mode) {
  motus_params p = motus_default_params();
  p.threads = 2;
  p.sampler_steps = 2;
  p.mode = mode;
  motus_model* m = NULL;
  motus_stream* ctx = NULL;
  int st = motus_model_load(model, &m);
  if (st == MOTUS_OK) st = motus_stream_create(m, &p, &ctx);
  motus_model_free(m); /* the stream keeps its own reference */
  if (st != MOTUS_OK) fprintf(stderr, "create(%s): %s: %s\n", model, motus_status_str(st), motus_last_error(NULL));
  CHECK(st == MOTUS_OK && ctx != NULL);
  return ctx;
}

/* One second of speech with one NaN at sample 8000, fed in 20 ms chunks at real-time pace: every
 * call OK, the process lives, 30 finite poses, one non-finite sample counted. Then an infinity
 * and a huge value: silence and a clamp, counted. */
static void nan_in_live_speech(const char* model, const float* speech, int rate) {
  motus_stream* ctx = create(model, MOTUS_MODE_LIVE);
  if (!ctx) return;
  const size_t n = (size_t)rate;
  float* s = malloc(n * sizeof(float));
  memcpy(s, speech, n * sizeof(float));
  s[n / 2] = NAN;
  s[n / 2 + 100] = INFINITY;
  s[n / 2 + 200] = 1e30f;
  const size_t chunk = (size_t)rate / 50;
  int all_ok = 1;
  for (size_t i = 0; i < n; i += chunk) {
    all_ok &= motus_stream_feed_audio(ctx, s + i, n - i < chunk ? n - i : chunk, rate) == MOTUS_OK;
    sleep_ms(20);
  }
  CHECK(all_ok);
  CHECK(motus_stream_finish(ctx) == MOTUS_OK);
  const long got = drain(ctx, 1000);
  CHECK(got >= 29 && got <= 31);
  motus_stats st = {0};
  st.size = sizeof st;
  CHECK(motus_stream_get_stats(ctx, &st) == MOTUS_OK);
  CHECK(st.audio_nonfinite == 2); /* the NaN and the infinity */
  CHECK(st.audio_clipped == 1);
  CHECK(st.audio_dropped == 0);
  printf("plugin C robustness: NaN/Inf/1e30 in live speech: %ld poses, %llu non-finite, %llu clipped\n", got,
         (unsigned long long)st.audio_nonfinite, (unsigned long long)st.audio_clipped);
  motus_stream_free(ctx);
  free(s);
}

/* Ten seconds handed over in one call: more than the live queue holds. The call says so, the
 * counter has the exact shortfall, and the stream goes on. */
static void overflow_is_reported(const char* model, const float* speech, size_t n_speech, int rate) {
  motus_stream* ctx = create(model, MOTUS_MODE_LIVE);
  if (!ctx) return;
  const size_t n = (size_t)rate * (MOTUS_LIVE_INPUT_SECONDS + 2);
  float* s = malloc(n * sizeof(float));
  for (size_t i = 0; i < n; ++i) s[i] = speech[i % n_speech];
  const int st = motus_stream_feed_audio(ctx, s, n, rate);
  CHECK(st == MOTUS_ERR_AUDIO_DROPPED);
  CHECK(strstr(motus_last_error(ctx), "full") != NULL);
  char message[512];
  snprintf(message, sizeof message, "%s", motus_last_error(ctx));
  motus_stats stats = {0};
  stats.size = sizeof stats;
  CHECK(motus_stream_get_stats(ctx, &stats) == MOTUS_OK);
  /* The queue's capacity is a power of two >= 8 s, so between 0 and 2 s are dropped, never 0. */
  CHECK(stats.audio_dropped > 0 && stats.audio_dropped <= (uint64_t)rate * 2);
  /* The feed recorded the drop as counts (no string on the feeding thread); the message words
   * them when asked, and they are the stream's own: this call dropped everything dropped so far. */
  char counts[96];
  snprintf(counts, sizeof counts, ": %llu samples dropped, %llu in all;", (unsigned long long)stats.audio_dropped,
           (unsigned long long)stats.audio_dropped);
  CHECK(strstr(message, counts) != NULL);
  /* A successful call clears the message. */
  motus_stats unsized = stats;
  unsized.size = 123456; /* not a size this library knows: refused, nothing written */
  CHECK(motus_stream_get_stats(ctx, &unsized) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strstr(motus_last_error(ctx), "size") != NULL);
  CHECK(motus_stream_set_guidance(ctx, 2.0f) == MOTUS_OK);
  CHECK(strcmp(motus_last_error(ctx), "") == 0);
  CHECK(motus_stream_set_guidance(ctx, -3.0f) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strlen(motus_last_error(ctx)) > 0);
  float g = 0;
  CHECK(motus_stream_get_guidance(ctx, &g) == MOTUS_OK && g == 2.0f);
  CHECK(strcmp(motus_last_error(ctx), "") == 0);
  CHECK(drain(ctx, 3) == 3); /* the stream runs on what it kept */
  printf("plugin C robustness: %.1f s fed at once: status %s, %llu samples dropped\n", (double)n / rate,
         motus_status_str(st), (unsigned long long)stats.audio_dropped);
  motus_stream_free(ctx); /* without finish: stops at once */
  free(s);
}

/* Offline: the whole clip in one call, NaN included; after finish every frame is waiting. */
static void offline_takes_everything(const char* model, const float* speech, size_t n, int rate) {
  motus_stream* ctx = create(model, MOTUS_MODE_OFFLINE);
  if (!ctx) return;
  float* s = malloc(n * sizeof(float));
  memcpy(s, speech, n * sizeof(float));
  s[n / 3] = NAN;
  CHECK(motus_stream_feed_audio(ctx, s, n, rate) == MOTUS_OK);
  CHECK(motus_stream_finish(ctx) == MOTUS_OK);
  const double seconds = (double)n / rate;
  const long got = drain(ctx, 1000000);
  CHECK(got >= (long)(seconds * 30) - 1 && got <= (long)(seconds * 30) + 1);
  motus_stats st = {0};
  st.size = sizeof st;
  CHECK(motus_stream_get_stats(ctx, &st) == MOTUS_OK);
  CHECK(st.audio_dropped == 0 && st.poses_dropped == 0 && st.audio_nonfinite == 1);
  CHECK(motus_stream_set_smoothing(ctx, 2.0f) == MOTUS_ERR_INVALID_ARGUMENT); /* offline: set at create */
  printf("plugin C robustness: offline %.2f s fed at once: %ld poses\n", seconds, got);
  motus_stream_free(ctx);
  free(s);
}

int main(int argc, char** argv) {
  const char* root = argc > 1 ? argv[1] : ".";
  char tiny[4096], wav[4096];
  snprintf(tiny, sizeof tiny, "%s/tests/data/stream_tiny_random.safetensors", root);
  snprintf(wav, sizeof wav, "%s/assets/samples/beat2_scott_excerpt.wav", root);
  size_t n = 0;
  int rate = 0;
  float* speech = read_wav(wav, &n, &rate);
  CHECK(speech != NULL && n > (size_t)rate * 4);
  if (!speech) return 1;

  motus_model* m = NULL;
  CHECK(motus_model_load(tiny, &m) == MOTUS_OK);
  motus_params bad = motus_default_params();
  motus_stream* ctx = NULL;
  bad.mode = (motus_mode)7;
  CHECK(motus_stream_create(m, &bad, &ctx) == MOTUS_ERR_INVALID_ARGUMENT && ctx == NULL);
  bad = motus_default_params();
  bad.space = (motus_space)-3;
  CHECK(motus_stream_create(m, &bad, &ctx) == MOTUS_ERR_INVALID_ARGUMENT && ctx == NULL);
  bad = motus_default_params();
  bad.sampler_steps = 5000;
  CHECK(motus_stream_create(m, &bad, &ctx) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strstr(motus_last_error(NULL), "5000") != NULL);
  bad = motus_default_params();
  bad.guidance = NAN;
  CHECK(motus_stream_create(m, &bad, &ctx) == MOTUS_ERR_INVALID_ARGUMENT);
  motus_model_free(m);

  nan_in_live_speech(tiny, speech, rate);
  overflow_is_reported(tiny, speech, n, rate);
  offline_takes_everything(tiny, speech, (size_t)rate * 4, rate);
  free(speech);
  if (failures) fprintf(stderr, "plugin C robustness: %d checks failed\n", failures);
  return failures ? 1 : 0;
}
