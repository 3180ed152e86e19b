#include "runtime/stream/audio_source.h"

namespace motus {

AudioSource::~AudioSource() = default;

}  // namespace motus
