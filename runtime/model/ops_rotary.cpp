#include <cmath>

#include "runtime/error.h"
#include "runtime/model/ops.h"

namespace motus::ops {

RotaryTable::RotaryTable(int max_len_, int C_, float base, int period) : max_len(max_len_), C(C_) {
  const int half = C / 2;
  const int P = period > 0 ? period : C;
  cos.resize(static_cast<size_t>(max_len) * half);
  sin.resize(cos.size());
  for (int i = 0; i < half; ++i) {
    const float inv = std::pow(base, -static_cast<float>((2 * i) % P) / static_cast<float>(P));
    for (int p = 0; p < max_len; ++p) {
      const float ang = static_cast<float>(p) * inv;
      cos[static_cast<size_t>(p) * half + i] = std::cos(ang);
      sin[static_cast<size_t>(p) * half + i] = std::sin(ang);
    }
  }
}

void rotary(OpContext& ctx, const RotaryTable& table, float* x, int B, int L, int ld, bool interleaved) {
  if (L > table.max_len) throw RuntimeError("rotary: sequence of " + std::to_string(L) + " exceeds the table");
  const int half = table.C / 2;
  ctx.pool.parallel_for(B * L, [&](int r0, int r1, int) {
    for (int r = r0; r < r1; ++r) {
      const int p = r % L;
      float* row = x + static_cast<long>(r / L) * L * ld + static_cast<long>(p) * ld;
      const float* c = table.cos.data() + static_cast<size_t>(p) * half;
      const float* s = table.sin.data() + static_cast<size_t>(p) * half;
      for (int i = 0; i < half; ++i) {
        float& a = interleaved ? row[2 * i] : row[i];
        float& b = interleaved ? row[2 * i + 1] : row[i + half];
        const float xa = a, xb = b;
        a = xa * c[i] - xb * s[i];
        b = xa * s[i] + xb * c[i];
      }
    }
  });
}

}  // namespace motus::ops
