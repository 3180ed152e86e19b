// Any byte string must either load as a library whose every take, row and search stays inside
// the buffer, or be refused with an InputError; nothing else (crash, other exception) is allowed.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "runtime/error.h"
#include "runtime/retrieval/library.h"
#include "runtime/retrieval/motion_descriptor.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    auto lib = motus::Library::from_file(motus::SafetensorsFile::from_memory(data, size, "fuzz"));
    for (int i = 0; i < static_cast<int>(lib->takes().size()); ++i) {
      const auto m = lib->motion(i);
      if (reinterpret_cast<const uint8_t*>(m.data()) < data ||
          reinterpret_cast<const uint8_t*>(m.data() + m.size()) > data + size)
        std::abort();
    }
    const auto m = lib->motion(0);
    const int frames = std::min(32, lib->takes()[0].frames);
    const std::vector<float> d = motus::motion_descriptors(m.data(), frames, 30);
    motus::WindowQuery q;
    q.descriptors = d.data();
    q.frames = frames;
    q.k = 3;
    for (const auto& w : lib->search(q))
      if (w.take < 0 || w.take >= static_cast<int>(lib->takes().size()) || w.start < 0 ||
          w.start + frames > lib->takes()[w.take].frames)
        std::abort();
  } catch (const motus::InputError&) {
  }
  return 0;
}
