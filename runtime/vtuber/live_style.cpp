#include "runtime/vtuber/live_style.h"

#include <algorithm>
#include <cstdio>

#include "runtime/error.h"

namespace motus::vtuber {

LiveStyle::LiveStyle(Pipeline& pipeline, int emotion, int identity)
    : p_(pipeline), emotion_(emotion), identity_(identity) {}

void LiveStyle::check(const HotkeyConfig& config, const std::string& source) const {
  for (size_t i = 0; i < config.bindings.size(); ++i) {
    const HotkeyAction& a = config.bindings[i].action;
    try {
      if (a.emotion) p_.emotion_index(*a.emotion);
      if (a.identity) p_.identity_index(*a.identity);
    } catch (const ArgumentError& e) {
      throw InputError(source, "binding " + std::to_string(i) + ": " + e.what());
    }
  }
}

std::string LiveStyle::apply(const HotkeyAction& a) {
  std::lock_guard<std::mutex> lock(mu_);
  std::string what;
  if (a.emotion || a.identity) {
    const int e = a.emotion ? p_.emotion_index(*a.emotion) : emotion_;
    const int i = a.identity ? p_.identity_index(*a.identity) : identity_;
    p_.set_style(e, i);
    emotion_ = e;
    identity_ = i;
    what += "emotion " + std::to_string(e) + ", identity " + std::to_string(i);
  }
  if (a.guidance || a.guidance_step) {
    float g = a.guidance ? *a.guidance : p_.guidance();
    if (a.guidance_step) g += *a.guidance_step;
    g = std::clamp(g, 0.0f, kMaxGuidance);
    p_.set_guidance(g);
    char buf[48];
    std::snprintf(buf, sizeof buf, "%sguidance %.2f", what.empty() ? "" : ", ", g);
    what += buf;
  }
  return what;
}

void LiveStyle::set_emotion(int emotion) {
  std::lock_guard<std::mutex> lock(mu_);
  p_.set_style(emotion, identity_);
  emotion_ = emotion;
}

int LiveStyle::emotion() const {
  std::lock_guard<std::mutex> lock(mu_);
  return emotion_;
}

int LiveStyle::identity() const {
  std::lock_guard<std::mutex> lock(mu_);
  return identity_;
}

}  // namespace motus::vtuber
