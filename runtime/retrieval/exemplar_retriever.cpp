#include "runtime/retrieval/exemplar_retriever.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <limits>

#include "runtime/error.h"
#include "runtime/model/generator.h"
#include "runtime/model/model.h"
#include "runtime/motion/representation.h"
#include "runtime/retrieval/library.h"
#include "runtime/stream/features.h"

namespace motus {

ExemplarRetriever::ExemplarRetriever(std::shared_ptr<const Library> library, const ModelConfig& model,
                                     std::vector<int> exclude)
    : lib_(std::move(library)), identities_(model.identities), part_names_(model.part_names), exclude_(std::move(exclude)) {
  // The library's own contract (fps, representation, skeleton, features) is checked at load
  // against the runtime's; the model's is too, so this only catches a model of another layout.
  if (model.rep_dim != kRepDim || model.audio_dim != kFeatureDim)
    throw InputError(lib_->path(), "library rows (" + std::to_string(kRepDim) + " columns, " + std::to_string(kFeatureDim) +
                                       " speech features) do not match the model's (" + std::to_string(model.rep_dim) +
                                       ", " + std::to_string(model.audio_dim) + ")");
  // Which identities have speech capture left after the exclusion: known once, asked every window.
  for (const std::string& sp : identities_) {
    bool any = false;
    for (int i = 0; i < static_cast<int>(lib_->takes().size()); ++i)
      any |= lib_->takes()[i].speaker == sp && lib_->takes()[i].has_speech() &&
             std::find(exclude_.begin(), exclude_.end(), i) == exclude_.end();
    has_speech_.push_back(any);
  }
}

void ExemplarRetriever::check_identity(int identity) const {
  const std::string& sp = identities_.at(identity);
  if (has_speech_[identity]) return;
  throw InputError(lib_->path(), "no capture with speech of speaker '" + sp +
                                     "' for retrieval (build one that has it: docs/library.md)");
}

bool ExemplarRetriever::retrieve(const WindowRequest& r, float* rows, uint8_t* parts) const {
  if (!r.speech || !r.features || r.identity < 0 || r.identity >= static_cast<int>(identities_.size())) return false;
  if (!has_speech_[r.identity] || r.frames > kMaxWindow) return false;
  const std::string& speaker = identities_[r.identity];
  WindowQuery q;
  q.on = MatchOn::Speech;
  q.descriptors = r.features;
  q.frames = r.frames;
  q.k = kCandidates;
  q.speaker = speaker;
  q.exclude = exclude_;
  q.min_gap = std::max(1, r.frames / 2);
  const std::vector<WindowMatch> found = lib_->search(q);
  if (found.empty()) return false;
  // Continuity with the committed motion: squared difference on the known frames' joint
  // rotations (columns past the root's; a position in the room says nothing about the gesture),
  // in units of the speech distance's spread so neither term swamps the other.
  const WindowMatch* best = &found.front();
  if (r.known && r.known_mask && found.size() > 1) {
    std::vector<double> cont(found.size(), 0.0);
    for (size_t c = 0; c < found.size(); ++c) {
      const float* m = lib_->motion(found[c].take).data() + static_cast<long>(found[c].start) * kRepDim;
      for (int f = 0; f < r.frames; ++f) {
        if (!r.known_mask[f]) continue;
        for (int j = kRootColumns; j < kRepDim; ++j) {
          const double d = m[static_cast<long>(f) * kRepDim + j] - r.known[static_cast<long>(f) * kRepDim + j];
          cont[c] += d * d;
        }
      }
    }
    const double speech_spread = std::max(1e-6, static_cast<double>(found.back().distance - found.front().distance));
    const double cont_spread = std::max(1e-6, *std::max_element(cont.begin(), cont.end()) -
                                                  *std::min_element(cont.begin(), cont.end()));
    double best_cost = std::numeric_limits<double>::infinity();
    for (size_t c = 0; c < found.size(); ++c) {
      const double cost = (found[c].distance - found.front().distance) / speech_spread + cont[c] / cont_spread;
      if (cost < best_cost) best_cost = cost, best = &found[c];
    }
  }
  const LibraryTake& take = lib_->takes()[best->take];
  std::memcpy(rows, lib_->motion(best->take).data() + static_cast<long>(best->start) * kRepDim,
              sizeof(float) * static_cast<size_t>(r.frames) * kRepDim);
  for (size_t p = 0; p < part_names_.size(); ++p)
    parts[p] = std::find(take.parts.begin(), take.parts.end(), part_names_[p]) != take.parts.end() ? 1 : 0;
  return true;
}

std::shared_ptr<const ExemplarSource> make_exemplars(const ModelConfig& model, bool live, const SamplerRequest& request,
                                                     const std::string& library_path, int identity,
                                                     const std::vector<std::string>& exclude) {
  const SamplerSettings s = resolve_sampler(&model, live, request);
  if (s.retrieval == Retrieval::Off) return nullptr;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(library_path, ec)) throw InputError(library_path, "no such motion library file");
  auto lib = std::shared_ptr<const Library>(Library::load(library_path));
  std::vector<int> ex;
  for (const std::string& name : exclude) {
    const auto t = lib->takes_named(name);
    if (t.empty()) throw ArgumentError("exclude", " '" + name + "' names no take of this library", lib->path() + ": ");
    ex.insert(ex.end(), t.begin(), t.end());
  }
  auto ret = std::make_shared<ExemplarRetriever>(std::move(lib), model, std::move(ex));
  if (identity >= 0 && identity < static_cast<int>(model.identities.size())) ret->check_identity(identity);
  return ret;
}

}  // namespace motus
