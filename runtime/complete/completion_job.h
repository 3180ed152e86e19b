// A completion request from a front end (`motus complete`, the Python package's motus.complete),
// resolved against a model: the keep mask, the sampler settings the model defaults to when none
// are given, speech features on the output's timeline, the thread pool. One owner for those
// rules, so the CLI and Python give the same motion for the same request.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "runtime/complete/completion.h"
#include "runtime/complete/completion_request.h"
#include "runtime/motion/clip.h"

namespace motus {

class Model;
class ExemplarSource;

struct CompletionJob {
  CompletionRequest request;
  bool has_audio = false;
  std::vector<float> pcm16k;  // speech aligned to the clip (t = 0 at its first frame), 16 kHz
  std::string audio_name = "audio";  // for messages
  std::optional<int> steps;          // unset: the model's offline steps
  std::optional<float> guidance;     // unset: the model's with speech, 1 without (the motion prior)
  std::optional<double> smooth_hz;   // unset: the model's
  std::string sampler = "ddim", uncond, precision = "fp32";
  std::string emotion = "0", identity = "0";
  // Retrieval-augmented sampling (#32): unset = the model's (off); the capture from `exemplars`
  // (runtime/retrieval/exemplar_retriever.h make_exemplars), needed when it resolves to on.
  // Windows without speech get no exemplar (the search matches on speech).
  std::string retrieval;  // "" = the model's
  std::optional<float> retrieval_strength;
  std::shared_ptr<const ExemplarSource> exemplars;
  uint64_t seed = 0;
  int threads = 0;  // 0 = every core
  std::function<void(int, int)> progress;
};

// Speech features for a timeline of `frames` frames: frame f is 1/30 s f of the audio; audio
// shorter than the clip is padded with silence, longer is cut. Throws InputError for a
// non-finite sample.
std::vector<float> timeline_features(const std::vector<float>& pcm16k, int frames, const std::string& source);

// Resamples `source` to the model's rate, builds the mask (errors name `source_name`), and
// completes it. `mask_out` / `stats` receive what was done, for the log.
MotionClip run_completion(std::shared_ptr<const Model> model, const MotionClip& source, const CompletionJob& job,
                          const std::string& source_name, CompletionStats* stats = nullptr,
                          CompletionMask* mask_out = nullptr);

}  // namespace motus
