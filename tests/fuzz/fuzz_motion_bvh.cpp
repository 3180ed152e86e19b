// libFuzzer: the BVH parser and the canonical conversion must reject bad input with InputError,
// never crash, hang or over-allocate.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "runtime/error.h"
#include "runtime/motion/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 16) return 0;
  std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    motus::BvhData b = motus::parse_bvh(text, "fuzz.bvh");
    motus::bvh_to_canonical(b, "fuzz.bvh");
  } catch (const motus::InputError&) {
  }
  return 0;
}
