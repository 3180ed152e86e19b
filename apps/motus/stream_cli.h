// Options shared by `motus render` and `motus live`: model, sampler and style, and the sink that
// gathers poses into a clip for the BVH / video writers.
#pragma once
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "runtime/motion/clip.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/render_offline.h"

namespace motus::cli {

struct StyleArgs {
  std::string model;  // empty: the shipped model (model_path.h finds it)
  int steps = -1;        // -1: the mode's default
  std::string sampler = "ddim";
  float guidance = -1;
  std::string emotion = "0", identity = "0";
  uint64_t seed = 0;
  int threads = 0;
  // Matrix-product arithmetic: "fp32" (exact) or "bf16" (needs AVX512_BF16/AMX; the engine
  // falls back to fp32 with a warning elsewhere). Goes into PipelineOptions::sampler.precision.
  std::string precision = "fp32";
  // Guidance's unconditional pass: "" (the model's), "style" or "speech" (ModelConfig::uncond).
  std::string uncond;
  // Root policy (runtime/stream/root_policy.h): "pinned" (in place, facing the camera) or "free".
  std::string root = "pinned";
  // Output low-pass cutoff, Hz (runtime/stream/pose_smoother.h): < 0 = the model's, 0 = off.
  double smooth = -1;
  // Retrieval-augmented sampling (#32): "" = the model's (off for the shipped model); strength
  // < 0 = the model's; library "" = $MOTUS_LIBRARY, else the shipped one.
  std::string retrieval;
  float retrieval_strength = -1;
  std::string library;
};

// --model, --steps, --sampler, --guidance, --uncond, --emotion, --identity, --seed, --threads,
// --precision, --retrieval, --retrieval-strength, --library: what every command that runs the model takes (help texts for the two whose
// defaults differ by command).
void add_sampler_options(CLI::App& app, StyleArgs& a, const char* steps_help, const char* guidance_help);
// The sampler options plus --root and --smooth: `render` and `live`.
void add_style_options(CLI::App& app, StyleArgs& a);
// Range checks of every option above that needs no model (steps, guidance, threads, smoothing),
// and the model file itself (found, readable); throws InputError naming the option.
void check_style_args(const StyleArgs& a);
// Applies the parsed options; throws InputError for a missing model or unknown style names.
void apply_style(Pipeline& p, const StyleArgs& a);
// The options a Pipeline takes from these arguments before it is built (root policy, smoothing,
// precision).
void apply_pipeline_options(PipelineOptions& o, const StyleArgs& a);
// Fills o from the arguments (mode, model, threads, seed, sampler with the mode's default step
// count, guidance from the model unless given), loads and returns the model. Checks the
// arguments first (check_style_args).
// With retrieval resolved to anything but off, also loads the library into o.exemplars.
std::shared_ptr<const Model> configure_pipeline(PipelineOptions& o, const StyleArgs& a, PipelineMode mode);
// The retrieval fields of a SamplerRequest from the arguments (checked, one-line errors).
void apply_retrieval(SamplerRequest& r, const StyleArgs& a);

// "off", "4 Hz low-pass, 53 ms lag" (live) or "..., lag taken out (14 ms early)" (offline), for the log.
std::string smoothing_label(const PipelineStats& st);

// Accumulates poses into a 30 fps clip (runtime/stream/render_offline.h).
using ClipSink = motus::ClipSink;

}  // namespace motus::cli
