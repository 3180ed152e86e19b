/* Drives libmotus through include/motus.h only, as a C host would: error paths always; with
 * the shipped model, the real speech sample fed from one thread while another polls poses. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "motus.h"

static int failures = 0;
#define CHECK(cond)                                                    \
  do {                                                                 \
    if (!(cond)) {                                                     \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                      \
    }                                                                  \
  } while (0)

/* 16-bit PCM WAV, first channel, as floats. */
static float* read_wav(const char* path, size_t* n, int* rate) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  unsigned char h[12];
  float* out = NULL;
  int channels = 0, bits = 0;
  if (fread(h, 1, 12, f) != 12 || memcmp(h, "RIFF", 4) || memcmp(h + 8, "WAVE", 4)) goto done;
  for (;;) {
    unsigned char c[8];
    if (fread(c, 1, 8, f) != 8) goto done;
    unsigned size = c[4] | c[5] << 8 | c[6] << 16 | (unsigned)c[7] << 24;
    if (!memcmp(c, "fmt ", 4)) {
      unsigned char fmt[16];
      if (size < 16 || fread(fmt, 1, 16, f) != 16) goto done;
      channels = fmt[2] | fmt[3] << 8;
      *rate = fmt[4] | fmt[5] << 8 | fmt[6] << 16 | fmt[7] << 24;
      bits = fmt[14] | fmt[15] << 8;
      fseek(f, size - 16, SEEK_CUR);
    } else if (!memcmp(c, "data", 4)) {
      if (bits != 16 || channels < 1) goto done;
      size_t frames = size / (2 * channels);
      short* raw = malloc(size);
      out = malloc(frames * sizeof(float));
      if (!raw || !out || fread(raw, 1, size, f) != size) { free(raw); free(out); out = NULL; goto done; }
      for (size_t i = 0; i < frames; ++i) out[i] = raw[i * channels] / 32768.0f;
      free(raw);
      *n = frames;
      goto done;
    } else {
      fseek(f, size + (size & 1), SEEK_CUR);
    }
  }
done:
  fclose(f);
  return out;
}

struct feeder { motus_context* ctx; const float* s; size_t n; int rate; int status; };

static void* feed(void* arg) {
  struct feeder* fd = arg;
  const size_t chunk = (size_t)fd->rate / 50; /* 20 ms, like an audio callback */
  for (size_t i = 0; i < fd->n && fd->status == MOTUS_OK; i += chunk) {
    size_t k = fd->n - i < chunk ? fd->n - i : chunk;
    fd->status = motus_feed_audio(fd->ctx, fd->s + i, k, fd->rate);
  }
  if (fd->status == MOTUS_OK) fd->status = motus_finish(fd->ctx);
  return NULL;
}

int main(int argc, char** argv) {
  const char* root = argc > 1 ? argv[1] : ".";
  char model[4096], wav[4096];
  snprintf(model, sizeof model, "%s/assets/models/default.safetensors", root);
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
  CHECK(strcmp(motus_bone_name(0), "Hips") == 0);
  CHECK(motus_bone_name(MOTUS_BONE_COUNT) == NULL);
  CHECK(motus_bone_parent(0) == -1);
  CHECK(motus_bone_parent(1) == 0);
  motus_destroy(NULL);

  FILE* mf = fopen(model, "rb");
  if (!mf) {
    printf("plugin C test: error paths ok; %s absent, end-to-end part skipped\n", model);
    return failures ? 1 : 77;
  }
  fclose(mf);

  size_t n = 0;
  int rate = 0;
  float* samples = read_wav(wav, &n, &rate);
  CHECK(samples != NULL && n > 0);
  if (!samples) return 1;

  motus_params p = motus_default_params();
  p.threads = 2;
  int st = motus_create(model, &p, &ctx);
  if (st != MOTUS_OK) {
    fprintf(stderr, "motus_create: %s: %s\n", motus_status_str(st), motus_last_error(NULL));
    return 1;
  }
  CHECK(motus_feed_audio(ctx, samples, 10, 7000) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strstr(motus_last_error(ctx), "7000") != NULL);
  CHECK(motus_set_style(ctx, 100000, 0) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_emotion_index(ctx, "0") == 0);

  struct feeder fd = {ctx, samples, n, rate, MOTUS_OK};
  pthread_t th;
  pthread_create(&th, NULL, feed, &fd);
  const double seconds = (double)n / rate;
  long got = 0;
  double last_time = -1;
  motus_pose pose;
  /* Poll until the feeder is done and the poses stop coming. */
  for (int idle = 0; idle < 3000;) {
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
      CHECK(isfinite(pose.root_position[1]));
    } else {
      CHECK(st == MOTUS_NOT_READY);
      struct timespec ts = {0, 5 * 1000 * 1000};
      nanosleep(&ts, NULL);
      ++idle;
    }
  }
  pthread_join(th, NULL);
  CHECK(fd.status == MOTUS_OK);
  motus_stats stats;
  CHECK(motus_get_stats(ctx, &stats) == MOTUS_OK);
  CHECK(stats.poses_out == (uint64_t)got);
  /* 30 poses per second of speech, give or take the last window's rounding. */
  CHECK(got >= (long)(seconds * 30) - 30);
  printf("plugin C test: %ld poses for %.2f s of speech, latency p95 %.1f ms, %llu misses\n", got, seconds,
         stats.latency_ms, (unsigned long long)stats.deadline_misses);
  motus_destroy(ctx);
  free(samples);
  return failures ? 1 : 0;
}
