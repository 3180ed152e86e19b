#include "runtime/vtuber/vmc_sink.h"

#include <charconv>
#include <exception>

#include <spdlog/spdlog.h>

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
  sender_.push(std::move(f));
}

void VmcSink::add_face(VmcFrame& f, const FaceWeights& face) const {
  const VmcOptions::BlendNames names = sender_.options().blend_names;
  if (!face.valid || names == VmcOptions::BlendNames::kOff) return;
  const auto& table = names == VmcOptions::BlendNames::kVrm1 ? kFacePresetNamesVrm1 : kFacePresetNames;
  f.blends.reserve(kFacePresets);
  for (int i = 0; i < kFacePresets; ++i) f.blends.emplace_back(table[static_cast<size_t>(i)], face.w[static_cast<size_t>(i)]);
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
      sender_.push(std::move(f));
    } catch (const std::exception& e) {
      // A pose the solver cannot take is skipped, not the end of the stream (the next one may be fine).
      spdlog::warn("vmc: retargeting failed for one pose: {}", e.what());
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
    if (close == std::string::npos) throw InputError("--vmc " + text, "unclosed '[' in IPv6 address");
    host = text.substr(1, close - 1);
    if (close + 1 < text.size()) {
      if (text[close + 1] != ':') throw InputError("--vmc " + text, "expected ':' after ']'");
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
      throw InputError("--vmc " + text, "port must be a number 1..65535");
    o.port = p;
  }
  return o;
}

}  // namespace motus::vtuber
