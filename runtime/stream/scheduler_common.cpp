#include "runtime/stream/scheduler_common.h"

#include <algorithm>

#include "runtime/motion/representation.h"

namespace motus {

const std::vector<float>& silence_feature_frame() {
  static const std::vector<float> frame = [] {
    // One second of zeros; the middle frame is clear of any edge effect.
    std::vector<float> zeros(kAudioRate, 0.0f);
    std::vector<float> f = extract_features(zeros.data(), zeros.size());
    const size_t t = f.size() / kFeatureDim;
    return std::vector<float>(f.begin() + (t / 2) * kFeatureDim, f.begin() + (t / 2 + 1) * kFeatureDim);
  }();
  return frame;
}

void FeatureTrack::append(const std::vector<float>& frames) { data_.insert(data_.end(), frames.begin(), frames.end()); }

const float* FeatureTrack::frame(int64_t f) const {
  if (f < first_ || f >= available()) return nullptr;
  return &data_[static_cast<size_t>(f - first_) * kFeatureDim];
}

void FeatureTrack::copy(int64_t begin, int n, float* out) const {
  const std::vector<float>& sil = silence_feature_frame();
  for (int i = 0; i < n; ++i) {
    const int64_t f = begin + i;
    float* dst = out + static_cast<size_t>(i) * kFeatureDim;
    if (f >= first_ && f < available()) {
      auto it = data_.begin() + static_cast<std::ptrdiff_t>((f - first_) * kFeatureDim);
      std::copy(it, it + kFeatureDim, dst);
    } else {
      std::copy(sil.begin(), sil.end(), dst);
    }
  }
}

void FeatureTrack::drop_before(int64_t f) {
  if (f <= first_) return;
  const int64_t n = std::min(f, available()) - first_;
  data_.erase(data_.begin(), data_.begin() + static_cast<std::ptrdiff_t>(n * kFeatureDim));
  first_ += n;
}

std::vector<Pose> decode_window(const std::vector<float>& rep, int frames, const Pose* start) {
  RootStart rs;
  if (start) {
    MotionClip one;
    one.resize(1);
    one.set_pose(0, *start);
    rs = root_start(one);
  }
  MotionClip clip = decode(std::span<const float>(rep.data(), static_cast<size_t>(frames) * kRepDim), frames, 30.0, rs);
  std::vector<Pose> out(frames);
  for (int i = 0; i < frames; ++i) out[i] = clip.pose(i);
  return out;
}

std::vector<float> encode_poses(const std::vector<Pose>& poses) {
  MotionClip clip;
  clip.resize(static_cast<int>(poses.size()));
  for (size_t i = 0; i < poses.size(); ++i) clip.set_pose(static_cast<int>(i), poses[i]);
  return encode(clip);
}

uint64_t window_seed(uint64_t seed, int64_t window) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * static_cast<uint64_t>(window + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace motus
