// "The model's default", resolved in one place. A caller says what it wants (SamplerRequest:
// unset fields are the model's choice for the mode); resolve_sampler turns that into the
// SamplerSettings the Generator runs, checking the ranges (sampler_limits.h). The Pipeline calls
// it once per stream, `motus complete` once per request; the Generator refuses anything
// unresolved. Errors name the parameter ("steps", "guidance"); each front end says it in its own
// words (the CLI checks its flags first, the C API maps them to MOTUS_ERR_INVALID_ARGUMENT).
#pragma once
#include <optional>

#include "runtime/model/generator.h"
#include "runtime/model/sampler_options.h"

namespace motus {

struct ModelConfig;

struct SamplerRequest {
  Sampler kind = Sampler::Ddim;
  std::optional<int> steps;       // unset: the model's for the mode (ModelConfig::default_steps)
  std::optional<float> guidance;  // unset: the model's for the mode (ModelConfig::default_guidance)
  ops::Precision precision = ops::Precision::fp32;
  Uncond uncond = Uncond::Model;
  std::optional<Retrieval> retrieval;  // unset: the model's (ModelConfig::retrieval; off without a file)
  // Unset: the model's (ModelConfig::retrieval_strength; the C API maps its 0 here). 0 given:
  // no effect, the output of retrieval off.
  std::optional<float> retrieval_strength;
};

// `config` null: a model without a file (the fallbacks of sampler_limits.h). Throws InputError
// naming "steps" or "guidance" for a value out of range.
SamplerSettings resolve_sampler(const ModelConfig* config, bool live, const SamplerRequest& request);

// With the exemplars the caller has (null: none): retrieval the request asked for without them
// throws ArgumentError naming "library"; the model's default steps aside to off (the bytes of
// off), so a default never fails a caller that brought no library.
void attach_exemplars(SamplerSettings& s, const SamplerRequest& request, const ExemplarSource* exemplars);

// The range checks alone (for a setting changed mid-stream).
void check_steps(int steps, const char* what = "steps");
void check_guidance(float guidance, const char* what = "guidance");
void check_retrieval_strength(float strength, const char* what = "retrieval-strength");

}  // namespace motus
