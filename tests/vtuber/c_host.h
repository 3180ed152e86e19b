/* What the C host tests share: a CHECK that counts failures, and a WAV reader (16-bit PCM,
 * first channel, as floats; plain C with no library, as a host would have it). One test
 * program per translation unit, so the static counter is the program's. */
#ifndef MOTUS_TEST_C_HOST_H
#define MOTUS_TEST_C_HOST_H
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;
#define CHECK(cond)                                                    \
  do {                                                                 \
    if (!(cond)) {                                                     \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                      \
    }                                                                  \
  } while (0)

/* 16-bit PCM WAV, first channel, as floats. */
static inline float* read_wav(const char* path, size_t* n, int* rate) {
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

#endif
