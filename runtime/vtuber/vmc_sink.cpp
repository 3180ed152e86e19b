#include "runtime/vtuber/vmc_sink.h"

#include <charconv>

#include "runtime/error.h"
#include "runtime/vtuber/vmc_pose.h"

namespace motus::vtuber {

VmcSink::VmcSink(const VmcOptions& options) : sender_(options) {}

VmcSink::VmcSink(const VmcOptions& options, RetargetSkeleton avatar, RetargetOptions retarget)
    : retargeter_(std::make_unique<Retargeter>(std::move(avatar), retarget)), sender_(options) {}

void VmcSink::on_pose(const TimedPose& pose) {
  const float t = static_cast<float>(pose.time);
  VmcFrame f = retargeter_ ? retargeted_to_vmc(retargeter_->solve(pose.pose), retargeter_->avatar(), t)
                           : pose_to_vmc(pose.pose, canonical_skeleton(), t);
  f.capture_time = pose.capture_time;
  f.publish_time = pose.publish_time;
  sender_.push(std::move(f));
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
