// Any byte string must either parse into tensors that lie inside the buffer or be refused
// with an InputError; nothing else (crash, other exception, out-of-bounds view) is allowed.
#include <cstdint>
#include <cstdlib>

#include "runtime/error.h"
#include "runtime/model/safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    auto f = motus::SafetensorsFile::from_memory(data, size, "fuzz");
    for (auto& [name, t] : f.tensors()) {
      if (t.data < data || t.data + t.bytes > data + size) std::abort();
      if (static_cast<size_t>(t.numel()) * motus::dtype_size(t.dtype) != t.bytes) std::abort();
    }
  } catch (const motus::InputError&) {
  }
  return 0;
}
