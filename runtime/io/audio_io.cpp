#include "runtime/io/audio_io.h"

#include <algorithm>
#include <cctype>

namespace motus {

PcmFormat parse_pcm_format(const std::string& s) {
  std::string l = s;
  std::transform(l.begin(), l.end(), l.begin(), [](unsigned char c) { return std::tolower(c); });
  if (l == "s16le" || l == "s16") return PcmFormat::S16LE;
  if (l == "f32le" || l == "f32") return PcmFormat::F32LE;
  throw InputError("", "unknown PCM format '" + s + "' (use s16le or f32le)");
}

std::vector<float> load_audio_16k(const std::string& path) {
  auto src = open_audio_file(path, 1 << 16);
  std::vector<float> all;
  AudioChunk c;
  while (src->read(c)) all.insert(all.end(), c.samples.begin(), c.samples.end());
  return all;
}

}  // namespace motus
