// Microphone capture through PortAudio. The callback only downmixes into a lock-free ring
// (no locks, no allocation, no logging); resampling and chunking happen on the reader's thread.
#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/ring_buffer.h"
#include "runtime/stream/audio_chunker.h"
#include "runtime/io/audio_io.h"

#include <fcntl.h>
#include <portaudio.h>
#include "runtime/logger.h"
#ifdef _WIN32
#include <io.h>
#else
#include <unistd.h>
#endif

#include <algorithm>
#include <atomic>
#include <cctype>
#include <thread>

namespace motus {
namespace {

// ALSA and JACK print pages of probing noise to stderr when no card exists; silence fd 2 while
// PortAudio starts so the user sees one clear line from motus instead. (WASAPI is quiet.)
#ifdef _WIN32
class QuietStderr {
 public:
  QuietStderr() {}  // user-provided: a guard, not an unused variable
};
#else
class QuietStderr {
 public:
  QuietStderr() {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (saved_ >= 0 && devnull >= 0) ::dup2(devnull, 2);
    if (devnull >= 0) ::close(devnull);
  }
  ~QuietStderr() {
    std::fflush(stderr);
    if (saved_ >= 0) {
      ::dup2(saved_, 2);
      ::close(saved_);
    }
  }

 private:
  int saved_ = -1;
};
#endif

// Pa_Initialize / Pa_Terminate are reference counted by PortAudio; one guard per user.
class PaSession {
 public:
  PaSession() {
    PaError err;
    {
      QuietStderr quiet;
      err = Pa_Initialize();
    }
    if (err != paNoError) throw RuntimeError(std::string("PortAudio: ") + Pa_GetErrorText(err));
  }
  ~PaSession() { Pa_Terminate(); }
  PaSession(const PaSession&) = delete;
  PaSession& operator=(const PaSession&) = delete;
};

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::vector<AudioDeviceInfo> enumerate() {
  std::vector<AudioDeviceInfo> out;
  const int n = Pa_GetDeviceCount();
  const PaDeviceIndex def = Pa_GetDefaultInputDevice();
  for (int i = 0; i < n; ++i) {
    const PaDeviceInfo* d = Pa_GetDeviceInfo(i);
    if (!d || d->maxInputChannels < 1) continue;
    const PaHostApiInfo* h = Pa_GetHostApiInfo(d->hostApi);
    out.push_back({i, d->name ? d->name : "?", h && h->name ? h->name : "?", d->maxInputChannels,
                   d->defaultSampleRate, i == def});
  }
  return out;
}

class MicrophoneSource final : public AudioSource {
 public:
  MicrophoneSource(const AudioDeviceInfo& dev, size_t chunk)
      : name_("microphone '" + dev.name + "'"), rate_(dev.default_rate > 0 ? dev.default_rate : 48000),
        ring_(static_cast<size_t>(rate_ * 4)), chunk_(rate_, chunk) {
    PaStreamParameters in{};
    in.device = dev.index;
    in.channelCount = std::min(dev.max_input_channels, 2);
    in.sampleFormat = paFloat32;
    in.suggestedLatency = Pa_GetDeviceInfo(dev.index)->defaultLowInputLatency;
    channels_ = in.channelCount;
    PaError err = Pa_OpenStream(&stream_, &in, nullptr, rate_, paFramesPerBufferUnspecified, paNoFlag, &callback, this);
    if (err != paNoError) throw RuntimeError(name_ + ": cannot open: " + Pa_GetErrorText(err));
    origin_ = now_seconds();
    err = Pa_StartStream(stream_);
    if (err != paNoError) {
      Pa_CloseStream(stream_);
      throw RuntimeError(name_ + ": cannot start: " + Pa_GetErrorText(err));
    }
  }
  ~MicrophoneSource() override {
    Pa_StopStream(stream_);
    Pa_CloseStream(stream_);
    if (ring_.dropped() > 0) logger().warn("{}: {} samples dropped (reader too slow)", name_, ring_.dropped());
  }

  std::string name() const override { return name_; }

  bool read(AudioChunk& out) override {
    float tmp[1024];
    while (chunk_.pending() < chunk_.chunk_samples()) {
      const size_t k = ring_.try_pop(tmp, sizeof tmp / sizeof tmp[0]);
      if (k > 0) {
        chunk_.add(tmp, k, false);
        continue;
      }
      if (Pa_IsStreamActive(stream_) != 1) {
        chunk_.add(nullptr, 0, true);
        return chunk_.take(out, true, origin_);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return chunk_.take(out, false, origin_);
  }

 private:
  static int callback(const void* input, void*, unsigned long frames, const PaStreamCallbackTimeInfo*,
                      PaStreamCallbackFlags, void* user) {
    auto* self = static_cast<MicrophoneSource*>(user);
    const float* x = static_cast<const float*>(input);
    if (!x) return paContinue;
    float mono[512];
    for (unsigned long f = 0; f < frames;) {
      const unsigned long k = std::min<unsigned long>(frames - f, 512);
      for (unsigned long i = 0; i < k; ++i) {
        float acc = 0;
        for (int c = 0; c < self->channels_; ++c) acc += x[(f + i) * self->channels_ + c];
        mono[i] = acc / self->channels_;
      }
      self->ring_.try_push(mono, k);
      f += k;
    }
    return paContinue;
  }

  PaSession session_;
  std::string name_;
  double rate_;
  int channels_ = 1;
  SpscRing<float> ring_;
  audio_detail::Chunker chunk_;
  PaStream* stream_ = nullptr;
  double origin_ = 0;
};

}  // namespace

std::vector<AudioDeviceInfo> list_input_devices() {
  PaSession session;
  return enumerate();
}

std::unique_ptr<AudioSource> open_microphone(const std::string& device, size_t chunk_samples) {
  PaSession session;  // keeps PortAudio up while the device is looked up
  const auto devs = enumerate();
  if (devs.empty())
    throw NoInputDevice("no audio input device found (PortAudio sees no capture device)");
  const AudioDeviceInfo* pick = nullptr;
  const std::string want = lower(device);
  if (want.empty() || want == "default") {
    for (auto& d : devs)
      if (d.is_default_input) pick = &d;
    if (!pick) pick = &devs.front();
  } else if (std::all_of(want.begin(), want.end(), [](unsigned char c) { return std::isdigit(c); })) {
    const int idx = std::stoi(want);
    for (auto& d : devs)
      if (d.index == idx) pick = &d;
    if (!pick) throw InputError("device " + device, "no input device with that index (see `motus devices`)");
  } else {
    for (auto& d : devs)
      if (lower(d.name).find(want) != std::string::npos) {
        pick = &d;
        break;
      }
    if (!pick) throw InputError("device '" + device + "'", "no input device name contains it (see `motus devices`)");
  }
  return std::make_unique<MicrophoneSource>(*pick, chunk_samples);
}

}  // namespace motus
