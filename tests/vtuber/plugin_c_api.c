/* Drives libmotus through include/motus.h only, as a C host would: the error paths, then end to
 * end (the real speech sample fed in real time from one thread while the main thread polls
 * poses) on the tiny random-weight model in tests/data, which is always in the tree, and again
 * on the shipped model when assets/models/default.safetensors is there. A missing tiny model
 * is a failure, never a skip. Then the lifetimes: a log callback, the first feed after create
 * against warm feeds, two streams on one model against one. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <sys/stat.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "motus.h"
#include "c_host.h"


struct feeder { motus_stream* ctx; const float* s; size_t n; int rate; int status; atomic_int done; };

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
    fd->status = motus_stream_feed_audio(fd->ctx, fd->s + i, k, fd->rate);
  }
  if (fd->status == MOTUS_OK) fd->status = motus_stream_finish(fd->ctx); /* returns once every pose is out */
  atomic_store(&fd->done, 1);
  return NULL;
}

/* One stream end to end on `path`: `seconds` of the sample speech. Returns the poses polled. */
static long end_to_end(const char* path, const float* samples, size_t n, int rate, int steps) {
  motus_model* model = NULL;
  int st = motus_model_load(path, &model);
  if (st != MOTUS_OK) {
    fprintf(stderr, "motus_model_load(%s): %s: %s\n", path, motus_status_str(st), motus_last_error(NULL));
    ++failures;
    return 0;
  }
  motus_model_info info = {0};
  info.size = sizeof info;
  CHECK(motus_model_info_get(model, &info) == MOTUS_OK);
  CHECK(info.live_steps >= 1 && info.offline_steps >= 1 && info.fps == 30 && info.emotions > 0);
  motus_params p = motus_default_params();
  p.threads = 2;
  p.sampler_steps = steps;
  /* Style names resolve on the model; a refused argument is named by its C function and parameter. */
  CHECK(motus_model_emotion_index(model, "0") == 0);
  CHECK(motus_model_emotion_index(model, "no-such-emotion") == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strstr(motus_last_error(NULL), "no-such-emotion") != NULL);
  CHECK(strstr(motus_last_error(NULL), "motus_model_emotion_index: name") != NULL);
  const int emotion1 = motus_model_emotion_index(model, "1");
  motus_stream* ctx = NULL;
  st = motus_stream_create(model, &p, &ctx);
  motus_model_free(model); /* the stream keeps it alive */
  if (st != MOTUS_OK) {
    fprintf(stderr, "motus_stream_create(%s): %s: %s\n", path, motus_status_str(st), motus_last_error(NULL));
    ++failures;
    return 0;
  }
  motus_stats stats = {0};
  stats.size = sizeof stats;
  CHECK(motus_stream_get_stats(ctx, &stats) == MOTUS_OK);
  /* 0 steps: the model file's live default, not a constant of the library. */
  CHECK(stats.sampler_steps == (steps > 0 ? steps : info.live_steps));
  CHECK(motus_stream_feed_audio(ctx, samples, 10, 7000) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strstr(motus_stream_last_error(ctx), "7000") != NULL);
  CHECK(motus_stream_set_style(ctx, 100000, 0) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strstr(motus_stream_last_error(ctx), "motus_stream_set_style: emotion") != NULL);
  CHECK(strstr(motus_stream_last_error(ctx), "100000") != NULL);
  float g = -1;
  CHECK(motus_stream_get_guidance(ctx, &g) == MOTUS_OK && g >= 0.0f && g <= 20.0f);
  CHECK(motus_stream_set_guidance(ctx, NAN) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_stream_set_guidance(ctx, 21.0f) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_stream_set_guidance(ctx, 2.5f) == MOTUS_OK);
  CHECK(motus_stream_get_guidance(ctx, &g) == MOTUS_OK && g == 2.5f);
  CHECK(motus_stream_get_guidance(ctx, NULL) == MOTUS_ERR_INVALID_ARGUMENT);
  float hz = -1;
  CHECK(motus_stream_get_smoothing(ctx, &hz) == MOTUS_OK && hz >= 0.0f && hz < 15.0f);
  CHECK(motus_stream_set_smoothing(ctx, NAN) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_stream_set_smoothing(ctx, 15.0f) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strstr(motus_stream_last_error(ctx), "15") != NULL);
  CHECK(strstr(motus_stream_last_error(ctx), "motus_stream_set_smoothing: cutoff_hz") != NULL);
  CHECK(motus_stream_set_smoothing(ctx, -1.0f) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_stream_set_smoothing(ctx, 3.0f) == MOTUS_OK);
  CHECK(motus_stream_get_smoothing(ctx, &hz) == MOTUS_OK && hz == 3.0f);
  CHECK(motus_stream_get_smoothing(ctx, NULL) == MOTUS_ERR_INVALID_ARGUMENT);

  struct feeder fd = {ctx, samples, n, rate, MOTUS_OK, 0};
  pthread_t th;
  CHECK(pthread_create(&th, NULL, feed, &fd) == 0);
  long got = 0, restyled = 0;
  float max_mouth = 0; /* the speech opens the mouth somewhere in 4 s */
  double last_time = -1;
  motus_pose pose;
  /* The eyes: the gaze with each pose, which changes (they turn against the head, saccade). */
  motus_gaze gaze, prev_gaze;
  memset(&prev_gaze, 0, sizeof prev_gaze);
  long eyes_moved = 0;
  gaze.size = 0;
  CHECK(motus_stream_get_gaze(ctx, &gaze) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_stream_get_gaze(ctx, NULL) == MOTUS_ERR_INVALID_ARGUMENT);
  gaze.size = sizeof gaze;
  CHECK(motus_stream_get_gaze(ctx, &gaze) == MOTUS_OK && gaze.yaw_deg == 0.0f && gaze.left_eye[3] == 1.0f);
  /* Poll while the feeder runs, then drain; 0.5 s without a pose after the end means no more.
   * (The cap only stops a broken build from hanging the test.) */
  for (int idle = 0, polls = 0; idle < 100 && polls < 60 * 200; ++polls) {
    st = motus_stream_poll_pose(ctx, -1.0, &pose);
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
      float mouth = 0;
      for (int e = 0; e < MOTUS_EXPRESSION_COUNT; ++e) CHECK(pose.expressions[e] >= 0.0f && pose.expressions[e] <= 1.0f);
      for (int e = 0; e < 5; ++e) mouth += pose.expressions[e];
      if (mouth > max_mouth) max_mouth = mouth;
      gaze.size = sizeof gaze;
      CHECK(motus_stream_get_gaze(ctx, &gaze) == MOTUS_OK);
      CHECK(isfinite(gaze.yaw_deg) && fabsf(gaze.yaw_deg) <= 90.0f && fabsf(gaze.pitch_deg) <= 90.0f);
      for (int k = 0; k < MOTUS_LOOK_COUNT; ++k) CHECK(gaze.look[k] >= 0.0f && gaze.look[k] <= 1.0f);
      CHECK(fabsf(gaze.left_eye[0] * gaze.left_eye[0] + gaze.left_eye[1] * gaze.left_eye[1] + gaze.left_eye[2] * gaze.left_eye[2] +
                  gaze.left_eye[3] * gaze.left_eye[3] - 1.0f) < 1e-4f);
      if (got > 1 && (fabsf(gaze.yaw_deg - prev_gaze.yaw_deg) > 0.05f || fabsf(gaze.pitch_deg - prev_gaze.pitch_deg) > 0.05f)) ++eyes_moved;
      prev_gaze = gaze;
      /* Style, guidance and smoothing changes mid-stream, from the polling thread. */
      if (got == 30) restyled = motus_stream_set_style(ctx, emotion1 >= 0 ? 1 : 0, 0) == MOTUS_OK &&
                                motus_stream_set_guidance(ctx, 1.5f) == MOTUS_OK && motus_stream_set_smoothing(ctx, 0.0f) == MOTUS_OK;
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
  CHECK(max_mouth > 0.3f);
  CHECK(eyes_moved * 5 >= got); /* on at least a fifth of the frames */
  CHECK(strcmp(motus_look_name(2), "LookLeft") == 0 && strcmp(motus_look_name_vrm1(0), "lookUp") == 0 &&
        motus_look_name(MOTUS_LOOK_COUNT) == NULL && motus_look_name(-1) == NULL);
  CHECK(strcmp(motus_expression_name(0), "A") == 0 && strcmp(motus_expression_name(5), "Blink") == 0);
  CHECK(strcmp(motus_expression_name_vrm1(6), "happy") == 0 && motus_expression_name(MOTUS_EXPRESSION_COUNT) == NULL);
  CHECK(motus_stream_get_smoothing(ctx, &hz) == MOTUS_OK && hz == 0.0f);
  CHECK(motus_stream_poll_pose(ctx, -1.0, &pose) == MOTUS_NOT_READY);
  CHECK(motus_stream_get_stats(ctx, &stats) == MOTUS_OK);
  CHECK(stats.poses_out == (uint64_t)got);
  CHECK(stats.audio_dropped == 0);
  CHECK(stats.latency_ms >= stats.median_latency_ms && stats.median_latency_ms > 0);
  /* Live at the default plan: a window every 2 frames at 30 Hz; the model's time per window is
   * measured. */
  CHECK(fabs(stats.window_budget_ms - 2000.0 / 30.0) < 1e-6);
  CHECK(stats.window_ms > 0);
  /* Every frame of the speech: 30 per second (the frame count rule of FEATURES.md). */
  const double seconds = (double)n / rate;
  CHECK(got >= (long)(seconds * 30) - 1 && got <= (long)(seconds * 30) + 1);
  printf("plugin C test: %s: %ld poses for %.2f s of speech, latency p50 %.1f / p95 %.1f ms, %llu misses\n", path,
         got, seconds, stats.median_latency_ms, stats.latency_ms, (unsigned long long)stats.deadline_misses);
  motus_stream_free(ctx);
  return got;
}

/* Log lines the library handed to the host. */
static atomic_int log_lines, log_bad_level;
static void on_log(int level, const char* message, void* user) {
  if (level < MOTUS_LOG_DEBUG || level > MOTUS_LOG_ERROR || !message || user != (void*)&log_lines)
    atomic_fetch_add(&log_bad_level, 1);
  atomic_fetch_add(&log_lines, 1);
}

/* This thread's CPU time: what a call costs the host's thread itself, whatever the scheduler
 * does with the library's threads meanwhile. */
static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* Resident set size of this process, bytes (Linux /proc). */
static long rss_bytes(void) {
  long pages = 0, resident = 0;
  FILE* f = fopen("/proc/self/statm", "r");
  if (!f) return -1;
  if (fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = -1;
  fclose(f);
  return resident * 4096L;
}

static int cmp_double(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : x > y;
}

/* The lifetimes on the shipped model: the first feed after create costs what a warm feed does
 * (the warm-up window ran in create), and a second stream on the same model costs far less
 * memory than the first (the packed weights are the model's, not the stream's). */
static void lifetimes(const char* path, const float* samples, size_t n, int rate) {
  const long rss0 = rss_bytes();
  motus_model* model = NULL;
  CHECK(motus_model_load(path, &model) == MOTUS_OK);
  if (!model) return;
  motus_params p = motus_default_params();
  p.threads = 2;
  motus_stream* a = NULL;
  CHECK(motus_stream_create(model, &p, &a) == MOTUS_OK);
  const size_t chunk = (size_t)rate / 50; /* 20 ms */
  double t0 = now_s();
  CHECK(motus_stream_feed_audio(a, samples, chunk, rate) == MOTUS_OK);
  const double first = now_s() - t0;
  double warm[40];
  for (int i = 0; i < 40; ++i) {
    struct timespec ts = {0, 20 * 1000 * 1000};
    nanosleep(&ts, NULL);
    t0 = now_s();
    CHECK(motus_stream_feed_audio(a, samples + (size_t)(i + 1) * chunk, chunk, rate) == MOTUS_OK);
    warm[i] = now_s() - t0;
  }
  qsort(warm, 40, sizeof warm[0], cmp_double);
  const double median = warm[20] > 1e-7 ? warm[20] : 1e-7;
  /* A warm-up window in the first feed would be thousands of times a warm feed (a model window
   * against a copy into a ring); a cold cache or a page fault, a few times. */
  CHECK(first / median < 50.0);
  const long rss1 = rss_bytes();
  motus_stream* b = NULL;
  CHECK(motus_stream_create(model, &p, &b) == MOTUS_OK);
  CHECK(b && motus_stream_feed_audio(b, samples, chunk * 10, rate) == MOTUS_OK);
  struct timespec ts = {0, 300 * 1000 * 1000};
  nanosleep(&ts, NULL); /* a few windows on b, so its buffers are touched */
  const long rss2 = rss_bytes();
  /* "N streams cost one copy of the weights" (motus.h): the second stream adds less than another
   * copy of them would. Not a fraction of the first stream's growth: how much of the memory-mapped
   * file RSS counts depends on the page cache, so rss1 - rss0 ranges from one to two file sizes. */
  struct stat st;
  CHECK(stat(path, &st) == 0);
  CHECK(rss1 - rss0 > 0 && rss2 - rss1 < (long)st.st_size);
  printf("plugin C test: first feed %.1f us vs warm median %.1f us of this thread's CPU (%.1fx); RSS model + stream %.1f MB, "
         "second stream +%.1f MB\n", first * 1e6, median * 1e6, first / median, (rss1 - rss0) / 1e6, (rss2 - rss1) / 1e6);
  motus_model_free(model); /* both streams still run on it */
  CHECK(motus_stream_finish(b) == MOTUS_OK);
  motus_stream_free(b);
  motus_stream_free(a);
  (void)n;
}

int main(int argc, char** argv) {
  const char* root = argc > 1 ? argv[1] : ".";
  char model[4096], tiny[4096], wav[4096];
  snprintf(model, sizeof model, "%s/assets/models/default.safetensors", root);
  snprintf(tiny, sizeof tiny, "%s/tests/data/stream_tiny_random.safetensors", root);
  snprintf(wav, sizeof wav, "%s/assets/samples/beat2_scott_excerpt.wav", root);

  /* Error paths: no crash, a status, a message naming the problem. */
  CHECK(strcmp(motus_status_str(MOTUS_OK), "ok") == 0);
  CHECK(strlen(motus_status_str(-12345)) > 0);
  CHECK(motus_stream_poll_pose(NULL, 0, NULL) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(motus_stream_set_guidance(NULL, 1.0f) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strcmp(motus_bone_name(0), "Hips") == 0);
  CHECK(motus_bone_name(MOTUS_BONE_COUNT) == NULL);
  CHECK(motus_bone_parent(0) == -1);
  CHECK(motus_bone_parent(1) == 0);
  motus_model* model0 = (motus_model*)1;
  CHECK(motus_model_load(NULL, &model0) == MOTUS_ERR_INVALID_ARGUMENT && model0 == NULL);
  CHECK(motus_model_load("/nonexistent/m.safetensors", &model0) == MOTUS_ERR_BAD_INPUT && model0 == NULL);
  CHECK(strstr(motus_last_error(NULL), "/nonexistent/m.safetensors") != NULL);
  motus_stream* s0 = (motus_stream*)1;
  motus_params p0 = motus_default_params();
  CHECK(p0.size == sizeof(motus_params));
  CHECK(motus_stream_create(NULL, &p0, &s0) == MOTUS_ERR_INVALID_ARGUMENT && s0 == NULL);
  CHECK(motus_stream_feed_audio(NULL, NULL, 0, 16000) == MOTUS_ERR_INVALID_ARGUMENT);
  CHECK(strcmp(motus_stream_last_error(NULL), "") == 0);
  CHECK(motus_log_set(NULL, NULL, 99) == MOTUS_ERR_INVALID_ARGUMENT);
  motus_model_free(NULL);
  motus_stream_free(NULL);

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
    /* The library's log lines reach the host's callback, at a valid level, with its pointer. */
    CHECK(motus_log_set(on_log, (void*)&log_lines, MOTUS_LOG_DEBUG) == MOTUS_OK);
    CHECK(end_to_end(tiny, samples, n4, rate, 2) > 0);
    CHECK(atomic_load(&log_lines) > 0 && atomic_load(&log_bad_level) == 0);
    /* Off: nothing more arrives. */
    CHECK(motus_log_set(on_log, (void*)&log_lines, MOTUS_LOG_OFF) == MOTUS_OK);
    const int before = atomic_load(&log_lines);
    CHECK(end_to_end(tiny, samples, (size_t)rate, rate, 2) > 0);
    CHECK(atomic_load(&log_lines) == before);
    CHECK(motus_log_set(NULL, NULL, MOTUS_LOG_INFO) == MOTUS_OK); /* back to stderr */
  }
  FILE* mf = fopen(model, "rb");
  if (mf) {
    fclose(mf);
    CHECK(end_to_end(model, samples, n4, rate, 0) > 0); /* 0: the live default, as a host that leaves it */
    lifetimes(model, samples, n, rate);
  } else {
    printf("plugin C test: %s not shipped yet: end to end ran on the tiny model only\n", model);
  }
  free(samples);
  if (failures) fprintf(stderr, "plugin C test: %d checks failed\n", failures);
  return failures ? 1 : 0;
}
