// Fuzzes the decode path from memory: libsndfile (every container it sniffs), downmix,
// resampling, chunking and the feature extractor. Bad input may throw InputError; anything
// else (a crash, a sanitizer report, another exception, a hang) is a bug.
#include "runtime/error.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"

#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    auto src = motus::open_audio_memory(data, size, "fuzz", 1024);
    motus::FeatureExtractor fx;
    motus::AudioChunk chunk;
    std::vector<float> frames;
    int64_t total = 0;
    // Bounded work per input: a header may claim hours of audio.
    while (total < 16000 * 4 && src->read(chunk)) {
      fx.push(chunk.samples.data(), chunk.samples.size());
      total += static_cast<int64_t>(chunk.samples.size());
      fx.pop(frames);
      frames.clear();
    }
    fx.finish();
    fx.pop(frames);
  } catch (const motus::InputError&) {
  }
  return 0;
}
