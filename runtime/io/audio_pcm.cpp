// Raw PCM from a pipe (stdin): what arecord, sox and ffmpeg emit with `-t raw`.
#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/stream/audio_chunker.h"
#include "runtime/io/audio_io.h"

#include "runtime/logger.h"
#ifdef _WIN32
#include <fcntl.h>
#include <io.h>
#else
#include <unistd.h>
#endif

#include <bit>
#include <cerrno>
#include <cstring>

namespace motus {
namespace {

static_assert(std::endian::native == std::endian::little, "PCM decoding assumes a little-endian host");

class PcmFdSource final : public AudioSource {
 public:
  PcmFdSource(int fd, std::string name, PcmFormat fmt, int rate, int channels, size_t chunk)
      : fd_(fd), name_(std::move(name)), fmt_(fmt), rate_(rate), channels_(channels),
        bytes_per_frame_((fmt == PcmFormat::S16LE ? 2 : 4) * channels), chunk_(rate, chunk), origin_(now_seconds()) {
#ifdef _WIN32
    _setmode(fd_, _O_BINARY);  // a pipe in text mode would turn CR LF bytes of the PCM into LF
#endif
  }

  std::string name() const override { return name_; }

  bool read(AudioChunk& out) override {
    while (!eof_ && chunk_.pending() < chunk_.chunk_samples()) fill();
    return chunk_.take(out, eof_, origin_);
  }

 private:
  void fill() {
    constexpr size_t kRead = 1 << 15;
    const size_t keep = bytes_.size();
    bytes_.resize(keep + kRead);
    ssize_t got;
    do {
      got = ::read(fd_, bytes_.data() + keep, kRead);
    } while (got < 0 && errno == EINTR);
    if (got < 0) throw RuntimeError(name_ + ": read failed: " + std::strerror(errno));
    bytes_.resize(keep + static_cast<size_t>(got));
    eof_ = got == 0;
    const size_t frames = bytes_.size() / bytes_per_frame_;
    floats_.resize(frames * channels_);
    if (fmt_ == PcmFormat::S16LE) {
      for (size_t i = 0; i < floats_.size(); ++i) {
        int16_t v;
        std::memcpy(&v, bytes_.data() + 2 * i, 2);
        floats_[i] = static_cast<float>(v) / 32768.0f;
      }
    } else if (!floats_.empty()) {
      std::memcpy(floats_.data(), bytes_.data(), floats_.size() * 4);
    }
    audio_detail::downmix_checked(floats_.data(), frames, channels_, rate_, frames_read_, name_, mono_);
    frames_read_ += static_cast<int64_t>(frames);
    bytes_.erase(bytes_.begin(), bytes_.begin() + static_cast<std::ptrdiff_t>(frames * bytes_per_frame_));
    chunk_.add(mono_.data(), frames, eof_);
    if (eof_ && !bytes_.empty())
      logger().warn("{}: stream ended inside a sample frame; dropped {} stray bytes", name_, bytes_.size());
  }

  int fd_;
  std::string name_;
  PcmFormat fmt_;
  int rate_, channels_;
  size_t bytes_per_frame_;
  audio_detail::Chunker chunk_;
  double origin_;
  bool eof_ = false;
  int64_t frames_read_ = 0;
  std::vector<unsigned char> bytes_;
  std::vector<float> floats_, mono_;
};

}  // namespace

std::unique_ptr<AudioSource> open_pcm_fd(int fd, const std::string& name, PcmFormat format, int rate, int channels,
                                         size_t chunk_samples) {
  if (rate < Resampler::kMinRate || rate > Resampler::kMaxRate)
    throw InputError(name, "unsupported sample rate " + std::to_string(rate) + " Hz");
  if (channels < 1 || channels > 64) throw InputError(name, "unsupported channel count " + std::to_string(channels));
  return std::make_unique<PcmFdSource>(fd, name, format, rate, channels, chunk_samples);
}

}  // namespace motus
