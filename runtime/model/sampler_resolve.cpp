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

void check_retrieval_strength(float strength, const char* what) {
  if (!std::isfinite(strength) || strength < 0.0f || strength > kMaxRetrievalStrength) {
    char msg[96];
    std::snprintf(msg, sizeof msg, "%g is outside 0..%g", strength, kMaxRetrievalStrength);
    throw InputError(what, msg);
  }
}

SamplerSettings resolve_sampler(const ModelConfig* config, bool live, const SamplerRequest& r) {
  SamplerSettings s;
  s.kind = r.kind;
  s.precision = r.precision;
  s.uncond = r.uncond;
  s.steps = r.steps ? *r.steps : config ? config->default_steps(live) : live ? kFallbackLiveSteps : kFallbackOfflineSteps;
  s.guidance = r.guidance ? *r.guidance : config ? config->default_guidance(live) : kFallbackGuidance;
  s.retrieval = r.retrieval ? *r.retrieval : config ? config->retrieval : Retrieval::Off;
  if (r.retrieval_strength) check_retrieval_strength(*r.retrieval_strength);
  const float fallback = config ? config->retrieval_strength : kFallbackRetrievalStrength;
  s.retrieval_strength = r.retrieval_strength ? *r.retrieval_strength : fallback;
  if (s.retrieval == Retrieval::Off) s.retrieval_strength = 0.0f;
  check_steps(s.steps);
  check_guidance(s.guidance);
  return s;
}

void attach_exemplars(SamplerSettings& s, const SamplerRequest& request, const ExemplarSource* exemplars) {
  s.exemplars = exemplars;
  if (s.retrieval == Retrieval::Off || exemplars) return;
  if (request.retrieval)
    throw ArgumentError("library", std::string(" is needed: retrieval ") + retrieval_name(s.retrieval) +
                                       " reads a motion library (a file, or $MOTUS_LIBRARY)");
  s.retrieval = Retrieval::Off;
  s.retrieval_strength = 0.0f;
}

}  // namespace motus
