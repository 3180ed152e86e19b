// What the scheduler needs from the model: a batch of windows in, de-normalised motion
// representation out. The real one wraps the engine's Generator (make_generator_model); tests wrap
// that one again (e.g. with a delay) to exercise the deadline path on the real engine.
#pragma once
#include <algorithm>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "runtime/model/generator.h"

namespace motus {

class Model;
class ThreadPool;

class WindowModel {
 public:
  virtual ~WindowModel() = default;
  // One frames x rep_dim() vector per request.
  virtual std::vector<std::vector<float>> generate(std::span<const WindowRequest> requests,
                                                   const SamplerSettings& settings) = 0;
  // The same into the caller's buffers (each frames x rep_dim()): the live model thread's path.
  // The engine writes them without allocating once warmed up; this default (a wrapper that only
  // overrides generate(), as the tests' slowed models do) copies generate()'s result.
  virtual void generate_into(std::span<const WindowRequest> requests, const SamplerSettings& settings,
                             std::span<float* const> outputs) {
    const std::vector<std::vector<float>> out = generate(requests, settings);
    for (size_t i = 0; i < out.size() && i < outputs.size(); ++i) std::copy(out[i].begin(), out[i].end(), outputs[i]);
  }
  virtual int rep_dim() const = 0;
  // The engine's counters (null for a test's stand-in). Read once the windows are done.
  virtual const GeneratorStats* generator_stats() const { return nullptr; }
  virtual const std::vector<std::string>& emotions() const = 0;
  virtual const std::vector<std::string>& identities() const = 0;
};

// The real engine: the Generator on `model` with its own thread pool of `threads`
// workers (0 = every hardware thread). Scratch is planned for `max_batch` x `max_frames`.
std::unique_ptr<WindowModel> make_generator_model(std::shared_ptr<const Model> model, int threads, int max_batch,
                                                  int max_frames);

// Loads a model file (throws InputError naming the file when it is missing or malformed).
std::shared_ptr<const Model> load_model_shared(const std::string& path);

// Resolves "neutral" / "2_scott" / "3" against a table; throws InputError naming `what`.
int resolve_style_name(const std::vector<std::string>& table, const std::string& name_or_index, const std::string& what);

}  // namespace motus
