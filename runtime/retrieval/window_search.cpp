#include "runtime/retrieval/window_search.h"

#include <cblas.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <queue>

#include "runtime/error.h"

namespace motus {

std::vector<int> sampled_offsets(int frames, int first_usable) {
  std::vector<int> o;
  for (int f = frames - 1; f >= first_usable; f -= kSampleStride) o.push_back(f);
  return o;
}

float window_distance(const DescriptorIndex& index, const WindowQuery& q, int take, int start) {
  const int W = q.frames, d = index.dim;
  for (const auto& range : index.ranges) {
    if (range.take != take) continue;
    if (start < 0 || start + W > range.frames || W < 1 + index.first_usable) return -1.0f;
    double dist = 0;
    for (const int o : sampled_offsets(W, index.first_usable)) {
      const float* row = index.scaled + (range.row + start + o) * d;
      for (int c = 0; c < d; ++c) {
        const double v = q.descriptors[static_cast<size_t>(o) * d + c] / index.scale[c] - row[c];
        dist += v * v;
      }
    }
    return static_cast<float>(dist);
  }
  return -1.0f;
}

std::vector<WindowMatch> search_windows(const DescriptorIndex& index, const WindowQuery& q,
                                        const std::vector<char>& allowed) {
  const int W = q.frames, d = index.dim;
  if (W < 1 + index.first_usable || W > kMaxWindow)
    throw InputError("window search", "window of " + std::to_string(W) + " frames is outside " +
                                          std::to_string(1 + index.first_usable) + ".." + std::to_string(kMaxWindow));
  if (q.k < 1) throw InputError("window search", "k must be at least 1");
  if (q.min_gap < 0 || q.min_gap > kMaxWindow) throw InputError("window search", "min_gap must be 0.." + std::to_string(kMaxWindow));
  if (!q.descriptors) throw InputError("window search", "no query descriptors");
  // Every frame, sampled or not: a NaN anywhere in the query is a caller's bug, never a distance.
  for (size_t i = 0; i < static_cast<size_t>(W) * d; ++i)
    if (!std::isfinite(q.descriptors[i])) throw InputError("window search", "query has a non-finite value");
  const std::vector<int> offs = sampled_offsets(W, index.first_usable);
  const int K = static_cast<int>(offs.size());
  // The query's sampled frames, scaled as the index rows are.
  std::vector<float> qs(static_cast<size_t>(K) * d);
  double qq = 0;
  for (int i = 0; i < K; ++i)
    for (int c = 0; c < d; ++c) {
      const float v = q.descriptors[static_cast<size_t>(offs[i]) * d + c] / index.scale[c];
      qs[static_cast<size_t>(i) * d + c] = v;
      qq += static_cast<double>(v) * v;
    }
  // Max-heap of the best k so far: the worst on top.
  auto worse = [](const WindowMatch& a, const WindowMatch& b) { return a.distance < b.distance; };
  std::priority_queue<WindowMatch, std::vector<WindowMatch>, decltype(worse)> best(worse);
  std::vector<float> dots;
  // With min_gap the greedy pick below looks at most at this many nearest windows: each pick
  // rules out at most 2 * min_gap - 1 of them (itself and its neighbours), so the k-th pick is
  // always among them, and the result is what a greedy pass over every window would give.
  const size_t keep = q.min_gap > 0 ? static_cast<size_t>(q.k) * (2 * q.min_gap - 1) : static_cast<size_t>(q.k);
  for (size_t r = 0; r < index.ranges.size(); ++r) {
    const auto& range = index.ranges[r];
    if (!allowed[r] || range.frames < W) continue;
    const int n = range.frames;
    // dots[t][i] = row t of the take . sampled query frame i: one (n x d) x (d x K) product.
    dots.resize(static_cast<size_t>(n) * K);
    const float* rows = index.scaled + range.row * d;
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n, K, d, 1.0f, rows, d, qs.data(), d, 0.0f, dots.data(), K);
    const float* norms = index.norms.data() + range.row;
    for (int s = 0; s + W <= n; ++s) {
      double dist = qq;
      for (int i = 0; i < K; ++i) {
        const int t = s + offs[i];
        dist += norms[t] - 2.0 * dots[static_cast<size_t>(t) * K + i];
      }
      // The expansion |q|^2 + |f|^2 - 2 q.f can dip just below zero for a window that is the query.
      const WindowMatch m{range.take, s, static_cast<float>(std::max(dist, 0.0))};
      if (best.size() < keep) {
        best.push(m);
      } else if (m.distance < best.top().distance) {
        best.pop();
        best.push(m);
      }
    }
  }
  std::vector<WindowMatch> near(best.size());
  for (size_t i = near.size(); i-- > 0;) {
    near[i] = best.top();
    best.pop();
  }
  if (q.min_gap == 0) return near;
  // Greedy, nearest first: a window within min_gap frames of a pick in its take is passed over.
  std::vector<WindowMatch> out;
  for (const WindowMatch& c : near) {
    if (static_cast<int>(out.size()) == q.k) break;
    if (std::none_of(out.begin(), out.end(), [&](const WindowMatch& o) {
          return o.take == c.take && std::abs(o.start - c.start) < q.min_gap;
        }))
      out.push_back(c);
  }
  return out;
}

}  // namespace motus
