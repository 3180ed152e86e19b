#include "runtime/stream/pose_smoother.h"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "runtime/error.h"

namespace motus {

void check_smooth_cutoff(double cutoff_hz, double fps, const std::string& what) {
  if (!std::isfinite(cutoff_hz) || cutoff_hz < 0.0 || !(fps > 0.0) || cutoff_hz >= fps / 2.0) {
    char msg[128];
    std::snprintf(msg, sizeof msg, "smoothing cutoff %g Hz is outside [0, %g) (0 = off; below the %g fps Nyquist limit)",
                  cutoff_hz, fps / 2.0, fps);
    throw ArgumentError(what, std::string(": ") + msg);
  }
}

PoseSmoother::PoseSmoother(double cutoff_hz, double fps) : cutoff_(cutoff_hz), fps_(fps) {
  check_smooth_cutoff(cutoff_hz, fps, "smoothing");
  if (!enabled()) return;
  // Bilinear transform of the analogue Butterworth prototype, pre-warped so the -3 dB point is
  // exactly at cutoff_hz.
  const double k = std::tan(std::numbers::pi * cutoff_hz / fps);
  const double q = std::numbers::sqrt2;
  const double norm = 1.0 / (1.0 + q * k + k * k);
  b_ = {k * k * norm, 2.0 * k * k * norm, k * k * norm};
  a_ = {1.0, 2.0 * (k * k - 1.0) * norm, (1.0 - q * k + k * k) * norm};
  // Group delay of B(z)/A(z) at z = 1, in samples: sum(k b_k)/sum(b_k) - sum(k a_k)/sum(a_k).
  const double sb = b_[0] + b_[1] + b_[2], sa = a_[0] + a_[1] + a_[2];
  lag_ = ((b_[1] + 2.0 * b_[2]) / sb - (a_[1] + 2.0 * a_[2]) / sa) / fps;
}

double PoseSmoother::step(Channel& c, double x) const {
  const double y = b_[0] * x + b_[1] * c.x1 + b_[2] * c.x2 - a_[1] * c.y1 - a_[2] * c.y2;
  c.x2 = c.x1;
  c.x1 = x;
  c.y2 = c.y1;
  c.y1 = y;
  return y;
}

void PoseSmoother::rest(size_t bones, const Pose& pose) {
  ch_.assign(3 + 4 * bones, Channel{});
  auto set = [](Channel& c, double v) { c = {v, v, v, v}; };
  for (int i = 0; i < 3; ++i) set(ch_[i], pose.root_position[i]);
  last_in_ = pose.rotations;
  for (size_t b = 0; b < bones; ++b)
    for (int i = 0; i < 4; ++i) set(ch_[3 + 4 * b + i], last_in_[b][i]);
  started_ = true;
}

namespace {
bool finite_pose(const Pose& p) {
  bool ok = std::isfinite(p.root_position.x) && std::isfinite(p.root_position.y) && std::isfinite(p.root_position.z);
  for (const glm::quat& q : p.rotations) ok = ok && std::isfinite(q.x + q.y + q.z + q.w);
  return ok;
}
}  // namespace

void PoseSmoother::apply(Pose& pose) {
  if (!enabled()) return;
  // One bad frame must not poison the recursive state for the rest of the stream: it passes
  // through as it is, and the filter restarts at rest on the next good one.
  if (!finite_pose(pose)) {
    started_ = false;
    return;
  }
  const size_t bones = pose.rotations.size();
  if (!started_ || last_in_.size() != bones) {
    rest(bones, pose);
    return;
  }
  for (int i = 0; i < 3; ++i) pose.root_position[i] = static_cast<float>(step(ch_[i], pose.root_position[i]));
  for (size_t b = 0; b < bones; ++b) {
    glm::quat q = pose.rotations[b];
    if (glm::dot(q, last_in_[b]) < 0.0f) q = -q;
    last_in_[b] = q;
    glm::quat y;
    for (int i = 0; i < 4; ++i) y[i] = static_cast<float>(step(ch_[3 + 4 * b + i], q[i]));
    const float n = glm::length(y);
    // A filtered quaternion can only be near zero if the input turned ~180 degrees within a
    // few frames; keep the input then rather than divide by ~0.
    pose.rotations[b] = n > 1e-6f ? y / n : q;
  }
}

AlignedPoseSmoother::AlignedPoseSmoother(double cutoff_hz, double fps)
    : smoother_(cutoff_hz, fps), advance_(static_cast<int>(std::lround(smoother_.lag_seconds() * fps))) {}

void AlignedPoseSmoother::push(TimedPose&& tp, const Emit& emit) {
  if (advance_ == 0) {
    smoother_.apply(tp.pose);
    emit(std::move(tp));
    return;
  }
  last_in_ = tp.pose;
  smoother_.apply(tp.pose);
  held_.push_back(std::move(tp));
  if (static_cast<int>(held_.size()) <= advance_) return;
  TimedPose out = std::move(held_.front());
  held_.pop_front();
  out.pose = held_.back().pose;  // the filtered pose `advance_` frames later
  emit(std::move(out));
}

void AlignedPoseSmoother::flush(const Emit& emit) {
  while (!held_.empty()) {
    Pose p = last_in_;
    smoother_.apply(p);
    TimedPose out = std::move(held_.front());
    held_.pop_front();
    out.pose = std::move(p);
    emit(std::move(out));
  }
}

}  // namespace motus
