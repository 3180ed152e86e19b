#include <cmath>

#include "runtime/model/ops.h"

namespace motus::ops {

void timestep_embedding(const float* t, int B, int d, float* out) {
  for (int b = 0; b < B; ++b)
    for (int i = 0; i < d / 2; ++i) {
      // float32 steps as in the twin: w = exp(2i * (-ln(10000)/d)), angle = t * w.
      const float wi = std::exp(static_cast<float>(2 * i) * (-std::log(10000.0f) / static_cast<float>(d)));
      const float ang = t[b] * wi;
      out[static_cast<long>(b) * d + 2 * i] = std::sin(ang);
      out[static_cast<long>(b) * d + 2 * i + 1] = std::cos(ang);
    }
}

void style_matrix(const float* identity_emb, int Ei, const int* identity, const float* emotion_emb, int Ee,
                  const int* emotion, const float* keep, int B, float* out) {
  const long S = static_cast<long>(Ei) * Ee;
  for (int b = 0; b < B; ++b) {
    const float* id = identity_emb + static_cast<long>(identity[b]) * Ei;
    const float* em = emotion_emb + static_cast<long>(emotion[b]) * Ee;
    for (int i = 0; i < Ei; ++i)
      for (int j = 0; j < Ee; ++j) out[b * S + i * Ee + j] = id[i] * em[j] * keep[b];
  }
}

}  // namespace motus::ops
