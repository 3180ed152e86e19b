// libFuzzer: the .npy parser must reject bad input with InputError, never crash, hang or
// over-allocate (shapes are checked against the bytes present before any allocation).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "runtime/error.h"
#include "runtime/motion/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 16) return 0;
  try {
    motus::parse_npy(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.npy");
  } catch (const motus::InputError&) {
  }
  return 0;
}
