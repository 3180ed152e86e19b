#include "runtime/model/sampler_resolve.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/model/sampler_limits.h"

namespace motus {

void check_steps(int steps, const char* what) {
  if (steps < kMinSteps || steps > kMaxSteps)
    throw ArgumentError(what, ": " + std::to_string(steps) + " is outside " + std::to_string(kMinSteps) + ".." + std::to_string(kMaxSteps));
}

void check_guidance(float guidance, const char* what) {
  if (!std::isfinite(guidance) || guidance < 0.0f || guidance > kMaxGuidance) {
    char msg[96];
    std::snprintf(msg, sizeof msg, "%g is outside 0..%g", guidance, kMaxGuidance);
    throw ArgumentError(what, std::string(": ") + msg);
  }
}

SamplerSettings resolve_sampler(const ModelConfig* config, bool live, const SamplerRequest& r) {
  SamplerSettings s;
  s.kind = r.kind;
  s.precision = r.precision;
  s.uncond = r.uncond;
  s.steps = r.steps ? *r.steps : config ? config->default_steps(live) : live ? kFallbackLiveSteps : kFallbackOfflineSteps;
  s.guidance = r.guidance ? *r.guidance : config ? config->default_guidance(live) : kFallbackGuidance;
  check_steps(s.steps);
  check_guidance(s.guidance);
  return s;
}

}  // namespace motus
