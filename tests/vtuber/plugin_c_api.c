/* Drives libmotus through include/motus.h only, as a C host would: the error paths, then end to
 * end (the real speech sample fed in real time from one thread while the main thread polls
 * poses) on the tiny random-weight model in tests/data, which is always in the tree, and again
 * on the shipped model when assets/models/default.safetensors is there. A missing tiny model
 * is a failure, never a skip. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "motus.h"
#include "c_host.h"


struct feeder { motus_context* ctx; const float* s; size_t n; int rate; int status; atomic_int done; };

/* Paced like an audio callback: 20 ms chunks at wall-clock speed (faster would overrun the
 * live input ring, which drops and counts, as a real-time stream should). */
static void* feed(void* arg) {
  struct feeder* fd = arg;
  const size_t chunk = (size_t)fd->rate / 50;
  struct timespec next;
  clock_gettime(CLOCK_MONOTONIC, &next);
  for (size_t i = 0; i < fd->n && fd->status == MOTUS_OK; i += chunk) {
    next.tv_nsec += 20 * 1000 * 1000;
    if (next.tv_nsec >= 1000000000L) { next.tv_nsec -= 1000000000L; ++next.tv_sec; }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
    size_t k = fd->n - i < chunk ? fd->n - i : chunk;
    fd->status = motus_feed_audio(fd->ctx, fd->s + i, k, fd->rate);
  }
  if (fd->status == MOTUS_OK) fd->status = motus_finish(fd->ctx); /* returns once every pose is out */
  atomic_store(&fd->done, 1);
  return NULL;
}

/* One stream end to end on `model`: `seconds` of the sample speech. Returns the poses polled. */
static long end_to_end(const char* model, const float* samples, size_t n, int rate, int steps) {
  motus_params p = motus_default_params();
  p.threads = 2;
  p.sampler_steps = steps;
  motus_context* ctx = NULL;
  int st = motus_create(model, &p, &ctx);
  if (st != MOTUS_OK) {
    fprintf(stderr, "motus_create(%s): %s: %s\n", model, motus_status_str(st), motus_last_error(NULL));
    ++failures;
    return 0;
  }
  CHECK(motus_feed_audio(ctx, samples, 10, 7000) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strstr(motus_last_error(ctx), "7000") != NULL);
  CHECK(motus_set_style(ctx, 100000, 0) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_emotion_index(ctx, "0") == 0);
  CHECK(motus_emotion_index(ctx, "no-such-emotion") == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strstr(motus_last_error(ctx), "no-such-emotion") != NULL);
  float g = -1;
  CHECK(motus_get_guidance(ctx, &g) == MOTUS_OK && g >= 0.0f && g <= 20.0f);
  CHECK(motus_set_guidance(ctx, NAN) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_set_guidance(ctx, 21.0f) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_set_guidance(ctx, 2.5f) == MOTUS_OK);
  CHECK(motus_get_guidance(ctx, &g) == MOTUS_OK && g == 2.5f);
  CHECK(motus_get_guidance(ctx, NULL) == MOTUS_ERR_INVALID_ARGUMENT);
  float hz = -1;
  CHECK(motus_get_smoothing(ctx, &hz) == MOTUS_OK && hz >= 0.0f && hz < 15.0f);
  CHECK(motus_set_smoothing(ctx, NAN) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_set_smoothing(ctx, 15.0f) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strstr(motus_last_error(ctx), "15") != NULL);
  CHECK(motus_set_smoothing(ctx, -1.0f) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_set_smoothing(ctx, 3.0f) == MOTUS_OK);
  CHECK(motus_get_smoothing(ctx, &hz) == MOTUS_OK && hz == 3.0f);
  CHECK(motus_get_smoothing(ctx, NULL) == MOTUS_ERR_INVALID_ARGUMENT);

  struct feeder fd = {ctx, samples, n, rate, MOTUS_OK, 0};
  pthread_t th;
  CHECK(pthread_create(&th, NULL, feed, &fd) == 0);
  long got = 0, restyled = 0;
  double last_time = -1;
  motus_pose pose;
  /* Poll while the feeder runs, then drain; 0.5 s without a pose after the end means no more.
   * (The cap only stops a broken build from hanging the test.) */
  for (int idle = 0, polls = 0; idle < 100 && polls < 60 * 200; ++polls) {
    st = motus_poll_pose(ctx, -1.0, &pose);
    if (st == MOTUS_OK) {
      idle = 0;
      ++got;
      CHECK(pose.time > last_time);
      last_time = pose.time;
      for (int b = 0; b < MOTUS_BONE_COUNT; ++b) {
        const float* q = pose.rotations[b];
        CHECK(fabsf(sqrtf(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) - 1.0f) < 1e-4f);
      }
      CHECK(isfinite(pose.root_position[0]) && isfinite(pose.root_position[1]) && isfinite(pose.root_position[2]));
      /* Style, guidance and smoothing changes mid-stream, from the polling thread. */
      if (got == 30) restyled = motus_set_style(ctx, motus_emotion_index(ctx, "1") >= 0 ? 1 : 0, 0) == MOTUS_OK &&
                                motus_set_guidance(ctx, 1.5f) == MOTUS_OK && motus_set_smoothing(ctx, 0.0f) == MOTUS_OK;
    } else {
      CHECK(st == MOTUS_NOT_READY);
      struct timespec ts = {0, 5 * 1000 * 1000};
      nanosleep(&ts, NULL);
      if (atomic_load(&fd.done)) ++idle;
    }
  }
  pthread_join(th, NULL);
  CHECK(fd.status == MOTUS_OK);
  CHECK(restyled == 1);
  CHECK(motus_get_smoothing(ctx, &hz) == MOTUS_OK && hz == 0.0f);
  CHECK(motus_poll_pose(ctx, -1.0, &pose) == MOTUS_NOT_READY);
  motus_stats stats;
  CHECK(motus_get_stats(ctx, &stats) == MOTUS_OK);
  CHECK(stats.poses_out == (uint64_t)got);
  CHECK(stats.audio_dropped == 0);
  CHECK(stats.latency_ms >= stats.median_latency_ms && stats.median_latency_ms > 0);
  /* Every frame of the speech: 30 per second (the frame count rule of FEATURES.md). */
  const double seconds = (double)n / rate;
  CHECK(got >= (long)(seconds * 30) - 1 && got <= (long)(seconds * 30) + 1);
  printf("plugin C test: %s: %ld poses for %.2f s of speech, latency p50 %.1f / p95 %.1f ms, %llu misses\n", model,
         got, seconds, stats.median_latency_ms, stats.latency_ms, (unsigned long long)stats.deadline_misses);
  motus_destroy(ctx);
  return got;
}

int main(int argc, char** argv) {
  const char* root = argc > 1 ? argv[1] : ".";
  char model[4096], tiny[4096], wav[4096];
  snprintf(model, sizeof model, "%s/assets/models/default.safetensors", root);
  snprintf(tiny, sizeof tiny, "%s/tests/data/stream_tiny_random.safetensors", root);
  snprintf(wav, sizeof wav, "%s/assets/samples/beat2_scott_excerpt.wav", root);

  /* Error paths: no crash, a status, a message naming the problem. */
  motus_context* ctx = (motus_context*)1;
  CHECK(motus_create(NULL, NULL, &ctx) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(ctx == NULL);
  CHECK(motus_create("/nonexistent/model.safetensors", NULL, &ctx) == MOTUS_ERR_BAD_INPUT);
  CHECK(ctx == NULL);
  CHECK(strstr(motus_last_error(NULL), "/nonexistent/model.safetensors") != NULL);
  CHECK(strcmp(motus_status_str(MOTUS_OK), "ok") == 0);
  CHECK(strlen(motus_status_str(-12345)) > 0);
  CHECK(motus_feed_audio(NULL, NULL, 0, 16000) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_poll_pose(NULL, 0, NULL) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_set_guidance(NULL, 1.0f) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strcmp(motus_bone_name(0), "Hips") == 0);
  CHECK(motus_bone_name(MOTUS_BONE_COUNT) == NULL);
  CHECK(motus_bone_parent(0) == -1);
  CHECK(motus_bone_parent(1) == 0);
  motus_destroy(NULL);

  size_t n = 0;
  int rate = 0;
  float* samples = read_wav(wav, &n, &rate);
  CHECK(samples != NULL && n > 0);
  if (!samples) return 1;
  /* 4 s of speech: several live windows, style changes, and the end of the stream. */
  const size_t n4 = (size_t)rate * 4 < n ? (size_t)rate * 4 : n;

  FILE* tf = fopen(tiny, "rb");
  CHECK(tf != NULL); /* the tiny model is part of the tree: missing is a failure */
  if (tf) {
    fclose(tf);
    CHECK(end_to_end(tiny, samples, n4, rate, 2) > 0);
  }
  FILE* mf = fopen(model, "rb");
  if (mf) {
    fclose(mf);
    CHECK(end_to_end(model, samples, n4, rate, 0) > 0); /* 0: the live default, as a host that leaves it */
  } else {
    printf("plugin C test: %s not shipped yet: end to end ran on the tiny model only\n", model);
  }
  free(samples);
  if (failures) fprintf(stderr, "plugin C test: %d checks failed\n", failures);
  return failures ? 1 : 0;
}
