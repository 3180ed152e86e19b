// VMC protocol frames (OSC 1.0 over UDP, see docs/vtuber.md): one frame is the root transform,
// every bone's local transform in Unity's left-handed space, /VMC/Ext/OK and one /VMC/Ext/T,
// split into OSC bundles that each fit one datagram. Only int32, float32 and string arguments
// are written: VMC receivers reject doubles.
#pragma once
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string_view>
#include <utility>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace motus::vtuber {

// The VMC protocol's datagram budget: stays under common path MTUs with headroom.
constexpr size_t kVmcMaxDatagram = 1200;

struct VmcBone {
  std::string_view name;  // Unity HumanBodyBones name; must outlive the frame (skeleton-owned)
  glm::vec3 position;     // local position, Unity space, metres
  glm::quat rotation;     // local rotation, Unity space, relative to the T-pose
};

struct VmcFrame {
  glm::vec3 root_position{0.0f};
  glm::quat root_rotation{1.0f, 0.0f, 0.0f, 0.0f};
  std::vector<VmcBone> bones;
  float time = 0.0f;  // seconds, sent as /VMC/Ext/T
  int32_t loaded = 1;  // /VMC/Ext/OK: 1 = avatar loaded and tracking
  // Expressions, sent as one /VMC/Ext/Blend/Val each and then one /VMC/Ext/Blend/Apply (none:
  // no Blend messages at all). Names must outlive the frame (static preset tables).
  std::vector<std::pair<std::string_view, float>> blends;
  // Not sent: motus clock times the frame's speech was captured and its pose published (NaN =
  // unknown; the clock's origin is arbitrary, so any finite value is a time), so the sender can
  // measure capture -> datagram latency and its own hop.
  double capture_time = std::numeric_limits<double>::quiet_NaN();
  double publish_time = std::numeric_limits<double>::quiet_NaN();
  double mouth_capture_time = std::numeric_limits<double>::quiet_NaN();  // the speech its blends show
};

// motus's canonical space is right-handed (Y up, facing +Z), Unity's is left-handed (Y up,
// facing +Z): the two differ by a mirror of X, which maps the character's left (+X here) onto
// Unity's -X. Rotations conjugate by the mirror: the axis, a pseudo-vector, flips Y and Z.
inline glm::vec3 to_unity(const glm::vec3& p) { return {-p.x, p.y, p.z}; }
inline glm::quat to_unity(const glm::quat& q) { return glm::quat(q.w, q.x, -q.y, -q.z); }

// Encodes `frame` as OSC bundles of at most `max_datagram` bytes each (each a complete
// datagram), or with `bundle` false as one bare OSC message per datagram (for receivers that
// cannot read bundles). Order: Root/Pos, Bone/Pos..., Blend/Val..., Blend/Apply, OK, T — T last
// so a receiver that applies on T sees the whole frame. Throws std::invalid_argument if one message cannot fit a datagram.
std::vector<std::vector<uint8_t>> encode_vmc_frame(const VmcFrame& frame, size_t max_datagram = kVmcMaxDatagram,
                                                   bool bundle = true);

}  // namespace motus::vtuber
