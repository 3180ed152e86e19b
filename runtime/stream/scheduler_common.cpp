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

void FeatureTrack::append(const std::vector<float>& frames) {
  for (size_t i = 0; i + kFeatureDim <= frames.size(); i += kFeatureDim)
    std::copy(frames.begin() + static_cast<std::ptrdiff_t>(i), frames.begin() + static_cast<std::ptrdiff_t>(i + kFeatureDim),
              data_.next_slot().begin());
}

const float* FeatureTrack::frame(int64_t f) const {
  if (f < first_ || f >= available()) return nullptr;
  return data_[static_cast<size_t>(f - first_)].data();
}

void FeatureTrack::copy(int64_t begin, int n, float* out) const {
  const std::vector<float>& sil = silence_feature_frame();
  for (int i = 0; i < n; ++i) {
    const int64_t f = begin + i;
    float* dst = out + static_cast<size_t>(i) * kFeatureDim;
    if (f >= first_ && f < available()) {
      const Frame& src = data_[static_cast<size_t>(f - first_)];
      std::copy(src.begin(), src.end(), dst);
    } else {
      std::copy(sil.begin(), sil.end(), dst);
    }
  }
}

void FeatureTrack::drop_before(int64_t f) {
  if (f <= first_) return;
  const int64_t n = std::min(f, available()) - first_;
  for (int64_t i = 0; i < n; ++i) data_.pop_front();
  first_ += n;
}

namespace {
RootStart start_of(const Pose* start) {
  if (!start) return {};
  const glm::quat hips = start->rotations.empty() ? glm::quat(1, 0, 0, 0) : start->rotations[0];
  return {start->root_position.x, start->root_position.z, heading_yaw(hips)};
}
}  // namespace

std::vector<Pose> decode_window(const std::vector<float>& rep, int frames, const Pose* start) {
  MotionClip clip;
  std::vector<Pose> out(frames);
  decode_window_into(rep.data(), frames, start, clip, out.data());
  return out;
}

void decode_window_into(const float* rep, int frames, const Pose* start, MotionClip& clip, Pose* out) {
  decode_into(std::span<const float>(rep, static_cast<size_t>(frames) * kRepDim), frames, 30.0, start_of(start), clip);
  for (int i = 0; i < frames; ++i) {
    out[i].root_position = clip.root_positions[i];
    out[i].rotations.assign(clip.rotations.begin() + static_cast<ptrdiff_t>(i) * kCanonicalBones,
                            clip.rotations.begin() + static_cast<ptrdiff_t>(i + 1) * kCanonicalBones);
  }
}

std::vector<float> encode_poses(const std::vector<Pose>& poses) {
  MotionClip clip;
  std::vector<float> out(poses.size() * kRepDim);
  encode_poses_into(poses.data(), static_cast<int>(poses.size()), clip, out.data());
  return out;
}

void encode_poses_into(const Pose* poses, int n, MotionClip& clip, float* out) {
  clip.fps = 30.0;
  clip.resize(n);
  for (int i = 0; i < n; ++i) clip.set_pose(i, poses[i]);
  encode_into(clip, std::span<float>(out, static_cast<size_t>(n) * kRepDim));
}

uint64_t window_seed(uint64_t seed, int64_t window) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * static_cast<uint64_t>(window + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace motus
