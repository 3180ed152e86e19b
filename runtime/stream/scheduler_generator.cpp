// The scheduler's WindowModel on the engine's Generator: the real model on its own thread pool.
#include <algorithm>
#include <cstdlib>

#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/stream/scheduler_model.h"
#include "runtime/thread_pool.h"

namespace motus {

namespace {
class GeneratorModel final : public WindowModel {
 public:
  GeneratorModel(std::shared_ptr<const Model> model, int threads, int max_batch, int max_frames)
      : model_(std::move(model)),
        pool_(threads > 0 ? threads : ThreadPool::hardware_threads()),
        gen_(*model_, pool_, GeneratorOptions{max_batch, max_frames}) {}

  std::vector<std::vector<float>> generate(std::span<const WindowRequest> requests,
                                           const SamplerSettings& settings) override {
    return gen_.generate(requests, settings);
  }
  void generate_into(std::span<const WindowRequest> requests, const SamplerSettings& settings,
                     std::span<float* const> outputs) override {
    gen_.generate_into(requests, settings, outputs);
  }
  int rep_dim() const override { return gen_.rep_dim(); }
  const GeneratorStats* generator_stats() const override { return &gen_.stats(); }
  const std::vector<std::string>& emotions() const override { return model_->config().emotions; }
  const std::vector<std::string>& identities() const override { return model_->config().identities; }

 private:
  std::shared_ptr<const Model> model_;
  ThreadPool pool_;
  Generator gen_;
};
}  // namespace

std::unique_ptr<WindowModel> make_generator_model(std::shared_ptr<const Model> model, int threads, int max_batch,
                                                  int max_frames) {
  return std::make_unique<GeneratorModel>(std::move(model), threads, max_batch, max_frames);
}

std::shared_ptr<const Model> load_model_shared(const std::string& path) { return Model::load(path); }

int resolve_style_name(const std::vector<std::string>& table, const std::string& name, const std::string& what) {
  for (size_t i = 0; i < table.size(); ++i)
    if (table[i] == name) return static_cast<int>(i);
  char* end = nullptr;
  const long v = std::strtol(name.c_str(), &end, 10);
  if (!name.empty() && end && *end == '\0') {
    if (v >= 0 && v < static_cast<long>(table.size())) return static_cast<int>(v);
    throw ArgumentError(what, ": index " + name + " out of range (the model has " + std::to_string(table.size()) + ")");
  }
  std::string known;
  for (size_t i = 0; i < table.size() && i < 12; ++i) known += (i ? ", " : "") + table[i];
  throw ArgumentError(what, ": unknown value '" + name + "' (the model knows: " + known + ")");
}

}  // namespace motus
