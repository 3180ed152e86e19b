// k-nearest-window search over per-frame descriptors (motion: motion_descriptor.h; speech: the
// speech features). A window of W frames is compared on every kSampleStride-th frame counted back
// from its last (W = 32: 8 frames), each frame's descriptor divided by the index's per-column
// scale, squared L2 summed: one matrix product per candidate take (OpenBLAS) and a sliding sum,
// so a query over the whole library costs a fraction of a millisecond (`motus bench library`).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace motus {

enum class MatchOn { Motion, Speech };

inline constexpr int kSampleStride = 4;
inline constexpr int kMaxWindow = 600;  // 20 s at 30 fps

// One kind of descriptor rows for the takes that have them (speech: only takes with speech).
struct DescriptorIndex {
  int dim = 0;
  const float* scaled = nullptr;   // rows x dim, each column divided by scale
  std::vector<float> owned;        // the rows when built at load (speech), else empty
  std::vector<float> scale;        // dim
  std::vector<float> norms;        // rows: squared L2 of each scaled row
  struct Range {
    int take = 0;
    int64_t row = 0;  // first row of the take in `scaled`
    int frames = 0;
  };
  std::vector<Range> ranges;  // per take that has rows, in take order
  // Frames of a window whose descriptors depend only on the window (motion: 1, the velocity of
  // the first frame reaches one frame back).
  int first_usable = 0;
};

struct WindowQuery {
  MatchOn on = MatchOn::Motion;
  const float* descriptors = nullptr;  // frames x dim, unscaled (motion_descriptors / raw features)
  int frames = 32;
  int k = 1;
  std::string speaker;        // only this speaker's takes; empty: every take
  std::vector<int> exclude;   // take indices left out (Library::takes_named)
  // 0: the k nearest windows, neighbours of one another included. N > 0: k distinct places:
  // no two matches in one take start under N frames apart (greedy, nearest first).
  int min_gap = 0;
};

struct WindowMatch {
  int take = -1;
  int start = 0;         // first frame of the window in its take
  float distance = 0;    // sum over the sampled frames of squared scaled L2
};

// The sampled frame offsets inside a window of `frames`, last frame first.
std::vector<int> sampled_offsets(int frames, int first_usable);

// The distance search_windows gives the window of `q.frames` at `start` of `take`; < 0 when the
// index has no such window (take without rows, or the window runs past its end).
float window_distance(const DescriptorIndex& index, const WindowQuery& q, int take, int start);

// The k nearest windows, nearest first. `allowed` holds one flag per range of the index (the
// library sets it from the query's speaker and exclusions). InputError on a bad query.
std::vector<WindowMatch> search_windows(const DescriptorIndex& index, const WindowQuery& q,
                                        const std::vector<char>& allowed);

}  // namespace motus
