// Wall-clock replay: lets live mode be run and measured from a file, without a sound card.
#include "runtime/clock.h"
#include "runtime/stream/audio_source.h"
#include "runtime/stream/features.h"

namespace motus {
namespace {

class PacedSource final : public AudioSource {
 public:
  PacedSource(std::unique_ptr<AudioSource> inner, double speed) : inner_(std::move(inner)), speed_(speed) {}
  std::string name() const override { return inner_->name(); }

  bool read(AudioChunk& out) override {
    if (!inner_->read(out)) return false;
    if (start_ < 0) start_ = now_seconds();
    const auto at = [&](int64_t sample) { return start_ + static_cast<double>(sample) / kAudioRate / speed_; };
    // Released when its last sample would have been captured live.
    sleep_until_seconds(at(out.first_sample + static_cast<int64_t>(out.samples.size())));
    out.capture_time = at(out.first_sample);
    return true;
  }

 private:
  std::unique_ptr<AudioSource> inner_;
  double speed_;
  double start_ = -1;
};

}  // namespace

std::unique_ptr<AudioSource> make_paced(std::unique_ptr<AudioSource> inner, double speed) {
  return std::make_unique<PacedSource>(std::move(inner), speed > 0 ? speed : 1.0);
}

}  // namespace motus
