// The edge of the runtime: audio from files (libsndfile), pipes and sound cards (PortAudio),
// each an AudioSource (runtime/stream/audio_source.h). Its own library (motus_io), linked by the
// CLI, the Python bindings and the tests that read audio files; the streaming runtime
// (motus_stream) and libmotus, which take samples from their host, do not link it.
#pragma once
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "runtime/error.h"
#include "runtime/stream/audio_source.h"

namespace motus {

// WAV (PCM 8/16/24/32, float 32/64), FLAC, OGG/Vorbis, ... through libsndfile; any rate and
// channel count, downmixed (mean of channels) and resampled to 16 kHz with libsamplerate.
// Capture times are the open time plus the sample position (as if captured live from then).
// Throws InputError(path, problem) for missing, empty, directory, unreadable or corrupt files.
std::unique_ptr<AudioSource> open_audio_file(const std::string& path, size_t chunk_samples = kDefaultChunkSamples);
// The file's duration from its header, seconds; 0 when it cannot tell (progress estimates only).
double audio_file_seconds(const std::string& path);

// The same decoder on an in-memory file (used by the fuzzer and by hosts that hold the bytes).
// `data` must outlive the source.
std::unique_ptr<AudioSource> open_audio_memory(const void* data, size_t size, const std::string& name,
                                               size_t chunk_samples = kDefaultChunkSamples);

enum class PcmFormat { S16LE, F32LE };
// "s16le" / "f32le" -> PcmFormat; throws InputError for anything else.
PcmFormat parse_pcm_format(const std::string& s);

// Raw interleaved PCM from a file descriptor (stdin = 0), e.g. `arecord -f S16_LE -r 16000 |`.
// `rate` and `channels` are what the producer sends; resampled and downmixed to 16 kHz mono.
std::unique_ptr<AudioSource> open_pcm_fd(int fd, const std::string& name, PcmFormat format, int rate,
                                         int channels = 1, size_t chunk_samples = kDefaultChunkSamples);
inline std::unique_ptr<AudioSource> open_stdin_pcm(PcmFormat format, int rate, int channels = 1,
                                                   size_t chunk_samples = kDefaultChunkSamples) {
  return open_pcm_fd(0, "stdin", format, rate, channels, chunk_samples);
}

// Thrown by open_microphone when the machine has no capture device (headless machines): a front
// end says what its user can do instead.
struct NoInputDevice : RuntimeError {
  using RuntimeError::RuntimeError;
};

// Microphone through PortAudio. `device`: "" or "default" = the default input device, a number
// = PortAudio device index, otherwise a case-insensitive substring of the device name.
// Throws NoInputDevice when none exists.
std::unique_ptr<AudioSource> open_microphone(const std::string& device = "",
                                             size_t chunk_samples = kDefaultChunkSamples);

struct AudioDeviceInfo {
  int index = 0;
  std::string name, host_api;
  int max_input_channels = 0;
  double default_rate = 0;
  bool is_default_input = false;
};
// Input-capable devices; empty when the machine has none. Throws RuntimeError only if
// PortAudio itself cannot start.
std::vector<AudioDeviceInfo> list_input_devices();

// Reads a whole file into memory as 16 kHz mono (for tests, training, short clips).
std::vector<float> load_audio_16k(const std::string& path);

}  // namespace motus
