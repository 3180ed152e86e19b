// Every audio input (file, stdin pipe, microphone, paced replay) behind one interface that
// delivers mono float chunks at kAudioRate (16 kHz) with capture timestamps on the motus clock.
// Sources decode, downmix and resample; they never compute features. The sources that touch
// files, pipes and sound cards live in the edge module runtime/io (audio_io.h), so that the
// streaming runtime links no device or file library.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace motus {

struct AudioChunk {
  std::vector<float> samples;  // mono, 16 kHz, nominally in [-1, 1]
  int64_t first_sample = 0;    // index of samples[0] since the source started
  double capture_time = 0;     // seconds on the motus clock (runtime/clock.h) of samples[0]
};

class AudioSource {
 public:
  virtual ~AudioSource();
  // Fills `out` (replacing its samples) with the next chunk; false at the end of the stream.
  // A live source blocks until a chunk is ready. Throws InputError on bad data.
  virtual bool read(AudioChunk& out) = 0;
  // For messages: the file path, "stdin", "microphone 'name'".
  virtual std::string name() const = 0;
};

// Default chunk: 10 ms at 16 kHz.
inline constexpr size_t kDefaultChunkSamples = 160;

// Replays `inner` at wall-clock speed: each chunk is released when its last sample would have
// been captured live, and stamped with the paced capture time. For testing live mode without a
// sound card. `speed` > 1 replays faster (2 = twice real time).
std::unique_ptr<AudioSource> make_paced(std::unique_ptr<AudioSource> inner, double speed = 1.0);

}  // namespace motus
