#include "runtime/vtuber/vmc_sink.h"

#include <charconv>
#include <exception>

#include <glm/gtc/quaternion.hpp>

#include "runtime/logger.h"

#include "runtime/error.h"
#include "runtime/thread_priority.h"
#include "runtime/vtuber/vmc_pose.h"

namespace motus::vtuber {

VmcSink::VmcSink(const VmcOptions& options) : sender_(options) {}

VmcSink::VmcSink(const VmcOptions& options, RetargetSkeleton avatar, RetargetOptions retarget)
    : retargeter_(std::make_unique<Retargeter>(std::move(avatar), retarget)), sender_(options) {
  solver_ = std::thread([this] { solve_loop(); });
}

VmcSink::~VmcSink() { close(); }

void VmcSink::on_pose(const TimedPose& pose) {
  if (retargeter_) {
    solve_queue_.push(pose);
    return;
  }
  VmcFrame f = pose_to_vmc(pose.pose, canonical_skeleton(), static_cast<float>(pose.time));
  f.capture_time = pose.capture_time;
  f.publish_time = pose.publish_time;
  add_face(f, pose.face);
  add_eyes(f, pose.face);
  sender_.push(std::move(f));
}

void VmcSink::add_eyes(VmcFrame& f, const FaceWeights& face) const {
  if (!face.valid) return;
  // Where the eyes sit under the canonical Head (the default avatar's), in its frame.
  static const glm::vec3 kEyeOffset(0.032f, 0.082f, 0.094f);
  for (bool left : {true, false}) {
    float yaw = 0, pitch = 0;
    eye_angles(face, left, sender_.options().look_bones, yaw, pitch);
    // Yaw about up (+ turns the eye toward the avatar's left, +X), pitch about the side (+ up).
    const glm::quat q = glm::angleAxis(glm::radians(yaw), glm::vec3(0, 1, 0)) *
                        glm::angleAxis(glm::radians(-pitch), glm::vec3(1, 0, 0));
    const glm::vec3 at(left ? kEyeOffset.x : -kEyeOffset.x, kEyeOffset.y, kEyeOffset.z);
    f.bones.push_back({left ? "LeftEye" : "RightEye", to_unity(at), to_unity(q)});
  }
}

void VmcSink::add_face(VmcFrame& f, const FaceWeights& face) const {
  const VmcOptions::BlendNames names = sender_.options().blend_names;
  if (!face.valid || names == VmcOptions::BlendNames::kOff) return;
  f.mouth_capture_time = face.mouth_capture_time;
  const auto& table = names == VmcOptions::BlendNames::kVrm1 ? kFacePresetNamesVrm1 : kFacePresetNames;
  f.blends.reserve(kFacePresets + kLookDirs);
  for (int i = 0; i < kFacePresets; ++i) f.blends.emplace_back(table[static_cast<size_t>(i)], face.w[static_cast<size_t>(i)]);
  const auto& look = names == VmcOptions::BlendNames::kVrm1 ? kLookNamesVrm1 : kLookNames;
  const std::array<float, kLookDirs> w = look_weights(face, sender_.options().look_blends);
  for (int i = 0; i < kLookDirs; ++i) f.blends.emplace_back(look[static_cast<size_t>(i)], w[static_cast<size_t>(i)]);
}

// One thread, in frame order: the solver warm-starts from the previous frame's solution.
void VmcSink::solve_loop() {
  // Below the motion tick and the model: woken by each pose, it must not take the core from them.
  lower_this_thread_priority(5);
  TimedPose pose;
  while (!solve_queue_.closed()) {
    if (!solve_queue_.pop_wait(pose, 0.1)) continue;
    try {
      VmcFrame f = retargeted_to_vmc(retargeter_->solve(pose.pose), retargeter_->avatar(), static_cast<float>(pose.time));
      f.capture_time = pose.capture_time;
      f.publish_time = pose.publish_time;
      add_face(f, pose.face);
      add_retargeted_eyes(f, retargeter_->avatar(), pose.face);
      sender_.push(std::move(f));
    } catch (const std::exception& e) {
      // A pose the solver cannot take is skipped, not the end of the stream (the next one may be fine).
      logger().warn("vmc: retargeting failed for one pose: {}", e.what());
    }
  }
}

void VmcSink::close() {
  solve_queue_.close();
  if (solver_.joinable()) solver_.join();
  sender_.close();
}

VmcStats VmcSink::stats() const {
  VmcStats s = sender_.stats();
  s.dropped += solve_queue_.dropped();  // poses the solver never got to
  return s;
}

std::unique_ptr<VmcSink> make_vmc_sink(const std::string& host, int port, double rate_hz) {
  VmcOptions o;
  o.host = host;
  o.port = port;
  o.rate_hz = rate_hz;
  return std::make_unique<VmcSink>(o);
}

VmcOptions parse_vmc_target(const std::string& text) {
  VmcOptions o;
  std::string host = text, port;
  if (!text.empty() && text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string::npos) throw ArgumentError("vmc", " " + text + ": unclosed '[' in IPv6 address");
    host = text.substr(1, close - 1);
    if (close + 1 < text.size()) {
      if (text[close + 1] != ':') throw ArgumentError("vmc", " " + text + ": expected ':' after ']'");
      port = text.substr(close + 2);
    }
  } else if (const auto colon = text.rfind(':'); colon != std::string::npos) {
    host = text.substr(0, colon);
    port = text.substr(colon + 1);
  }
  if (!host.empty()) o.host = host;
  if (!port.empty()) {
    int p = 0;
    const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), p);
    if (ec != std::errc() || end != port.data() + port.size() || p <= 0 || p > 65535)
      throw ArgumentError("vmc", " " + text + ": port must be a number 1..65535");
    o.port = p;
  }
  return o;
}

}  // namespace motus::vtuber
