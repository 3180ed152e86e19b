#include "runtime/retrieval/baselines.h"

#include <algorithm>
#include <random>

#include "runtime/contract.h"
#include "runtime/error.h"
#include "runtime/motion/representation.h"

namespace motus {

namespace {

bool in_scope(const Library& lib, int take, const BaselineScope& s) {
  return (s.speaker.empty() || lib.takes()[take].speaker == s.speaker) &&
         std::find(s.exclude.begin(), s.exclude.end(), take) == s.exclude.end();
}

// eval.baseline_plan: window starts every (window - overlap), the last flush with the end.
std::vector<int> plan(int total, int window, int overlap) {
  if (total <= window) return {0};
  std::vector<int> s;
  for (int t = 0; t + window <= total; t += window - overlap) s.push_back(t);
  if (s.back() + window < total) s.push_back(total - window);
  return s;
}

}  // namespace

std::vector<float> random_clip_baseline(const Library& lib, int frames, const BaselineScope& scope, uint64_t seed) {
  std::vector<int> pool;
  for (int i = 0; i < static_cast<int>(lib.takes().size()); ++i)
    if (in_scope(lib, i, scope)) pool.push_back(i);
  if (pool.empty()) throw InputError(lib.path(), "no take for the random-clip baseline (speaker '" + scope.speaker + "')");
  std::mt19937_64 rng(seed);
  const int take = pool[rng() % pool.size()];
  const auto m = lib.motion(take);
  const int n = lib.takes()[take].frames;
  const int start = static_cast<int>(rng() % static_cast<uint64_t>(n));
  std::vector<float> out(static_cast<size_t>(frames) * kRepDim);
  for (int t = 0; t < frames; ++t)
    std::copy_n(m.begin() + static_cast<size_t>((start + t) % n) * kRepDim, kRepDim, out.begin() + static_cast<size_t>(t) * kRepDim);
  return out;
}

std::vector<float> speech_nearest_neighbour(const Library& lib, const float* features, int frames,
                                            const BaselineScope& scope, int segment, int hop) {
  const int overlap = segment - hop;
  std::vector<double> acc(static_cast<size_t>(frames) * kRepDim, 0.0), wsum(frames, 0.0);
  std::vector<float> piece(static_cast<size_t>(segment) * kFeatureDim);
  WindowQuery q;
  q.on = MatchOn::Speech;
  q.frames = segment;
  q.speaker = scope.speaker;
  q.exclude = scope.exclude;
  for (int s : plan(frames, segment, overlap)) {
    // A short tail repeats its last frame to a whole segment (as eval.py pads it).
    for (int t = 0; t < segment; ++t)
      std::copy_n(features + static_cast<size_t>(std::min(s + t, frames - 1)) * kFeatureDim, kFeatureDim,
                  piece.begin() + static_cast<size_t>(t) * kFeatureDim);
    q.descriptors = piece.data();
    const auto best = lib.search(q);
    if (best.empty())
      throw InputError(lib.path(), "no speech of " + std::to_string(segment) + " frames for the nearest-neighbour baseline (speaker '" +
                                       scope.speaker + "')");
    const float* w = lib.motion(best[0].take).data() + static_cast<size_t>(best[0].start) * kRepDim;
    const int n = std::min(segment, frames - s);
    const int k = std::min(overlap, n);
    for (int t = 0; t < n; ++t) {
      double ramp = 1.0;
      if (s > 0 && t < k) ramp = (t + 1.0) / (k + 1.0);
      if (s + n < frames && t >= n - k) ramp = std::min(ramp, (k - (t - (n - k))) / (k + 1.0));
      for (int c = 0; c < kRepDim; ++c) acc[static_cast<size_t>(s + t) * kRepDim + c] += ramp * w[static_cast<size_t>(t) * kRepDim + c];
      wsum[s + t] += ramp;
    }
  }
  std::vector<float> out(acc.size());
  for (int t = 0; t < frames; ++t)
    for (int c = 0; c < kRepDim; ++c)
      out[static_cast<size_t>(t) * kRepDim + c] =
          static_cast<float>(acc[static_cast<size_t>(t) * kRepDim + c] / std::max(wsum[t], 1e-9));
  return out;
}

}  // namespace motus
