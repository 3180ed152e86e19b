// File and in-memory sources through libsndfile. Decoding is incremental (a block at a time),
// so memory stays bounded however long the file is.
#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/stream/audio_chunker.h"
#include "runtime/io/audio_io.h"

#include <sndfile.h>
#include "runtime/logger.h"

#include <cstring>
#include <filesystem>
#include <system_error>

namespace motus {
namespace {

constexpr sf_count_t kBlockFrames = 4096;
constexpr int kMaxChannels = 256;

struct MemFile {
  const unsigned char* data;
  sf_count_t size;
  sf_count_t pos = 0;
};

sf_count_t mem_len(void* u) { return static_cast<MemFile*>(u)->size; }
sf_count_t mem_seek(sf_count_t off, int whence, void* u) {
  auto* m = static_cast<MemFile*>(u);
  sf_count_t p = whence == SEEK_SET ? off : whence == SEEK_CUR ? m->pos + off : m->size + off;
  if (p < 0 || p > m->size) return -1;
  m->pos = p;
  return p;
}
sf_count_t mem_read(void* dst, sf_count_t n, void* u) {
  auto* m = static_cast<MemFile*>(u);
  if (n < 0) return 0;
  const sf_count_t k = std::min(n, m->size - m->pos);
  if (k > 0) std::memcpy(dst, m->data + m->pos, static_cast<size_t>(k));
  m->pos += k;
  return k;
}
sf_count_t mem_write(const void*, sf_count_t, void*) { return 0; }
sf_count_t mem_tell(void* u) { return static_cast<MemFile*>(u)->pos; }

class SndfileSource final : public AudioSource {
 public:
  SndfileSource(SNDFILE* sf, const SF_INFO& info, std::string name, size_t chunk, std::unique_ptr<MemFile> mem)
      : sf_(sf), info_(info), name_(std::move(name)), mem_(std::move(mem)), chunk_(info.samplerate, chunk),
        origin_(now_seconds()) {}
  ~SndfileSource() override { sf_close(sf_); }

  std::string name() const override { return name_; }

  bool read(AudioChunk& out) override {
    while (!eof_ && chunk_.pending() < chunk_.chunk_samples()) decode_block();
    return chunk_.take(out, eof_, origin_);
  }

 private:
  void decode_block() {
    interleaved_.resize(static_cast<size_t>(kBlockFrames) * info_.channels);
    const sf_count_t got = sf_readf_float(sf_, interleaved_.data(), kBlockFrames);
    if (got < 0 || (got == 0 && sf_error(sf_) != SF_ERR_NO_ERROR)) {
      throw InputError(name_, std::string("decode error after ") + std::to_string(frames_read_) +
                                  " samples: " + sf_strerror(sf_));
    }
    if (got > 0) {
      audio_detail::downmix_checked(interleaved_.data(), static_cast<size_t>(got), info_.channels,
                                    info_.samplerate, frames_read_, name_, mono_);
      frames_read_ += got;
    }
    eof_ = got == 0;
    chunk_.add(mono_.data(), got > 0 ? static_cast<size_t>(got) : 0, eof_);
    if (eof_) finish_checks();
  }

  void finish_checks() {
    if (frames_read_ == 0) throw InputError(name_, "contains no audio samples");
    // libsndfile trims a data chunk that claims more than the file holds; the audio that is
    // there is decoded correctly, but the user should know the file is cut short.
    if (info_.frames != SF_COUNT_MAX && info_.frames > frames_read_)
      logger().warn("{}: header promises {} samples, file holds {} (truncated file?)", name_, info_.frames,
                   frames_read_);
    const char* log = nullptr;
    char buf[2048];
    sf_command(sf_, SFC_GET_LOG_INFO, buf, sizeof buf);
    log = buf;
    if (std::strstr(log, "exceeds") || std::strstr(log, "should be"))
      logger().warn("{}: header claims more data than the file holds; decoded the {} samples present", name_,
                   frames_read_);
  }

  SNDFILE* sf_;
  SF_INFO info_;
  std::string name_;
  std::unique_ptr<MemFile> mem_;
  audio_detail::Chunker chunk_;
  double origin_;
  bool eof_ = false;
  int64_t frames_read_ = 0;
  std::vector<float> interleaved_, mono_;
};

void check_info(const SF_INFO& info, const std::string& name) {
  if (info.channels < 1 || info.channels > kMaxChannels)
    throw InputError(name, "unsupported channel count " + std::to_string(info.channels));
  if (info.samplerate < Resampler::kMinRate || info.samplerate > Resampler::kMaxRate)
    throw InputError(name, "unsupported sample rate " + std::to_string(info.samplerate) + " Hz (supported " +
                               std::to_string(static_cast<int>(Resampler::kMinRate)) + ".." +
                               std::to_string(static_cast<int>(Resampler::kMaxRate)) + " Hz)");
}

std::string sf_problem(SNDFILE* sf) {
  std::string msg = sf_strerror(sf);
  while (!msg.empty() && (msg.back() == '\n' || msg.back() == '.' || msg.back() == ' ')) msg.pop_back();
  return "not a readable audio file (libsndfile: " + msg + ")";
}

std::unique_ptr<AudioSource> wrap(SNDFILE* sf, SF_INFO& info, const std::string& name, size_t chunk,
                                  std::unique_ptr<MemFile> mem) {
  try {
    check_info(info, name);
  } catch (...) {
    sf_close(sf);
    throw;
  }
  return std::make_unique<SndfileSource>(sf, info, name, chunk, std::move(mem));
}

}  // namespace

std::unique_ptr<AudioSource> open_audio_file(const std::string& path, size_t chunk_samples) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError(path, "no such file");
  if (fs::is_directory(st)) throw InputError(path, "is a directory, not an audio file");
  if (!fs::is_regular_file(st)) throw InputError(path, "not a regular file");
  if (fs::file_size(path, ec) == 0) throw InputError(path, "empty file (0 bytes)");
  SF_INFO info{};
  SNDFILE* sf = sf_open(path.c_str(), SFM_READ, &info);
  if (!sf) throw InputError(path, sf_problem(nullptr));
  return wrap(sf, info, path, chunk_samples, nullptr);
}

double audio_file_seconds(const std::string& path) {
  SF_INFO info{};
  SNDFILE* sf = sf_open(path.c_str(), SFM_READ, &info);
  if (!sf) return 0.0;
  sf_close(sf);
  return info.samplerate > 0 && info.frames > 0 ? static_cast<double>(info.frames) / info.samplerate : 0.0;
}

std::unique_ptr<AudioSource> open_audio_memory(const void* data, size_t size, const std::string& name,
                                               size_t chunk_samples) {
  if (size == 0) throw InputError(name, "empty file (0 bytes)");
  auto mem = std::make_unique<MemFile>(MemFile{static_cast<const unsigned char*>(data), static_cast<sf_count_t>(size)});
  static SF_VIRTUAL_IO io{mem_len, mem_seek, mem_read, mem_write, mem_tell};
  SF_INFO info{};
  SNDFILE* sf = sf_open_virtual(&io, SFM_READ, &info, mem.get());
  if (!sf) throw InputError(name, sf_problem(nullptr));
  return wrap(sf, info, name, chunk_samples, std::move(mem));
}

}  // namespace motus
