#include "runtime/motion/representation.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/quaternion.hpp>

#include "runtime/error.h"

namespace motus {
namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}

RepLayout build_layout() {
  const Skeleton& s = canonical_skeleton();
  RepLayout l{};
  int col = 0;
  for (int p = 0; p < kPartCount; ++p) {
    l.parts[p].begin = col;
    if (p == static_cast<int>(Part::Root)) {
      l.rot6d[0] = col + 4;
      col += kRootColumns;
    }
    for (int b : s.bones_of(static_cast<Part>(p))) {
      if (b == 0) continue;  // the root's 6D sits inside the root block
      l.rot6d[b] = col;
      col += 6;
    }
    l.parts[p].end = col;
  }
  if (col != kRepDim || s.bones[0].part != Part::Root)
    throw RuntimeError("representation layout does not match the canonical skeleton");
  return l;
}

}  // namespace

const RepLayout& rep_layout() {
  static const RepLayout l = build_layout();
  return l;
}

float heading_yaw(const glm::quat& hips) {
  glm::dvec3 f = glm::dquat(hips) * glm::dvec3(0, 0, 1);
  return static_cast<float>(std::atan2(f.x, f.z));
}

RootStart root_start(const MotionClip& clip) {
  if (clip.frames() == 0) return {};
  return {clip.root_positions[0].x, clip.root_positions[0].z, heading_yaw(clip.rot(0, 0))};
}

void quat_to_6d(const glm::quat& q, float* out6) {
  glm::dmat3 m = glm::mat3_cast(glm::dquat(q));
  for (int c = 0; c < 2; ++c)
    for (int r = 0; r < 3; ++r) out6[c * 3 + r] = static_cast<float>(m[c][r]);
}

glm::quat quat_from_6d(const float* in6) {
  glm::dvec3 a(in6[0], in6[1], in6[2]), b(in6[3], in6[4], in6[5]);
  double la = glm::length(a);
  if (!(la > 1e-12)) return glm::quat(1, 0, 0, 0);
  a /= la;
  b -= glm::dot(a, b) * a;
  double lb = glm::length(b);
  if (!(lb > 1e-12)) return glm::quat(1, 0, 0, 0);
  b /= lb;
  glm::dmat3 m(a, b, glm::cross(a, b));
  return glm::quat(glm::normalize(glm::quat_cast(m)));
}

std::vector<float> encode(const MotionClip& clip) {
  std::vector<float> rep(static_cast<size_t>(clip.frames()) * kRepDim, 0.0f);
  encode_into(clip, rep);
  return rep;
}

void encode_into(const MotionClip& clip, std::span<float> rep) {
  const RepLayout& L = rep_layout();
  const int T = clip.frames();
  if (static_cast<int>(clip.rotations.size()) != T * kCanonicalBones)
    throw InputError(clip.meta.file, "clip rotations do not match its frame count");
  if (rep.size() != static_cast<size_t>(T) * kRepDim)
    throw RuntimeError("encode_into: the output is not frames x kRepDim");
  std::fill(rep.begin(), rep.end(), 0.0f);
  // Each frame's heading is recomputed where it is needed (no per-call buffer: the live tick
  // encodes a window's context every hop and must not allocate).
  for (int t = 0; t < T; ++t) {
    float* row = rep.data() + static_cast<size_t>(t) * kRepDim;
    const double yaw_t = heading_yaw(clip.rot(t, 0));
    // Velocity terms of frame 0 copy frame 1's so the column has no artificial zero.
    const int tv = (t == 0) ? std::min(1, T - 1) : t;
    if (tv > 0) {
      const double yaw_v = tv == t ? yaw_t : heading_yaw(clip.rot(tv, 0));
      double dyaw = wrap_angle(yaw_v - heading_yaw(clip.rot(tv - 1, 0)));
      glm::dvec3 d = glm::dvec3(clip.root_positions[tv]) - glm::dvec3(clip.root_positions[tv - 1]);
      double c = std::cos(yaw_v), s = std::sin(yaw_v);
      // Rotate the world displacement by -yaw about +Y into the heading frame.
      double lx = c * d.x - s * d.z, lz = s * d.x + c * d.z;
      row[0] = static_cast<float>(dyaw * clip.fps);
      row[1] = static_cast<float>(lx * clip.fps);
      row[2] = static_cast<float>(lz * clip.fps);
    }
    row[3] = clip.root_positions[t].y;
    glm::dquat heading = glm::angleAxis(yaw_t, glm::dvec3(0, 1, 0));
    glm::quat local_root = glm::quat(glm::inverse(heading) * glm::dquat(clip.rot(t, 0)));
    quat_to_6d(local_root, row + L.rot6d[0]);
    for (int b = 1; b < kCanonicalBones; ++b) quat_to_6d(clip.rot(t, b), row + L.rot6d[b]);
  }
}

MotionClip decode(std::span<const float> rep, int frames, double fps, const RootStart& start) {
  MotionClip clip;
  decode_into(rep, frames, fps, start, clip);
  return clip;
}

void decode_into(std::span<const float> rep, int frames, double fps, const RootStart& start, MotionClip& clip) {
  if (frames < 0 || rep.size() != static_cast<size_t>(frames) * kRepDim)
    throw InputError("motion representation", "expected " + std::to_string(frames) + " x " +
                                                   std::to_string(kRepDim) + " values, got " +
                                                   std::to_string(rep.size()));
  if (!(fps > 0)) throw InputError("motion representation", "fps must be positive");
  const RepLayout& L = rep_layout();
  clip.fps = fps;
  clip.resize(frames);
  double yaw = start.yaw, x = start.x, z = start.z;
  for (int t = 0; t < frames; ++t) {
    const float* row = rep.data() + static_cast<size_t>(t) * kRepDim;
    if (t > 0) {
      yaw += row[0] / fps;
      double c = std::cos(yaw), s = std::sin(yaw);
      double lx = row[1] / fps, lz = row[2] / fps;
      x += c * lx + s * lz;
      z += -s * lx + c * lz;
    }
    clip.root_positions[t] = glm::vec3(static_cast<float>(x), row[3], static_cast<float>(z));
    glm::dquat heading = glm::angleAxis(yaw, glm::dvec3(0, 1, 0));
    clip.rot(t, 0) = glm::quat(glm::normalize(heading * glm::dquat(quat_from_6d(row + L.rot6d[0]))));
    for (int b = 1; b < kCanonicalBones; ++b) clip.rot(t, b) = quat_from_6d(row + L.rot6d[b]);
  }
}

void RepStats::normalize(std::span<float> rep) const {
  if (mean.size() != kRepDim || std.size() != kRepDim) throw RuntimeError("RepStats: not kRepDim wide");
  for (size_t i = 0; i < rep.size(); ++i) rep[i] = (rep[i] - mean[i % kRepDim]) / std[i % kRepDim];
}

void RepStats::denormalize(std::span<float> rep) const {
  if (mean.size() != kRepDim || std.size() != kRepDim) throw RuntimeError("RepStats: not kRepDim wide");
  for (size_t i = 0; i < rep.size(); ++i) rep[i] = rep[i] * std[i % kRepDim] + mean[i % kRepDim];
}

}  // namespace motus
