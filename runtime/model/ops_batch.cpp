#include <cstring>

#include "runtime/model/ops.h"

namespace motus::ops {

void spread_rows(float* x, const int* slot, int B, size_t row_floats) {
  // Last first: slot[b] <= b, and every reader of row u comes at or after u's first row, so no
  // row is overwritten before it has been copied.
  for (int b = B - 1; b >= 0; --b)
    if (slot[b] != b)
      std::memcpy(x + static_cast<size_t>(b) * row_floats, x + static_cast<size_t>(slot[b]) * row_floats,
                  sizeof(float) * row_floats);
}

}  // namespace motus::ops
