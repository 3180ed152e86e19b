#include "runtime/retrieval/exemplar_retriever.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "runtime/error.h"
#include "runtime/logger.h"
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

// One window with known frames and no stream around it (a completion's kept frames): the
// exemplar must join the kept motion, not jump to where the capture happens to be. Each free
// frame takes the exemplar plus the gap between the known motion and the exemplar at the nearest
// known frame before it (after it, when none is before), fading with a half-life of
// kAlignHalfLife frames, as a motion-matching engine blends into a new clip (inertialization).
void ExemplarRetriever::align_to_known(const WindowRequest& r, float* rows) {
  const int T = r.frames;
  const double fade = std::pow(0.5, 1.0 / kAlignHalfLife);
  for (int f = 0; f < T; ++f) {
    if (r.known_mask[f]) continue;
    int p = f - 1;
    while (p >= 0 && !r.known_mask[p]) --p;
    if (p < 0) {  // no known frame before: the next one after, if any
      p = f + 1;
      while (p < T && !r.known_mask[p]) ++p;
      if (p >= T) continue;
    }
    const float w = static_cast<float>(std::pow(fade, std::abs(f - p)));
    const float* k = r.known + static_cast<long>(p) * kRepDim;
    const float* e = rows + static_cast<long>(p) * kRepDim;
    float* out = rows + static_cast<long>(f) * kRepDim;
    for (int j = 0; j < kRepDim; ++j) out[j] += w * (k[j] - e[j]);
  }
}

// A stream's windows (live): the gap to a newly picked piece of capture is measured once, at the
// last known frame before the window's free frames, and fades with stream time (half-life
// kAlignHalfLife frames) over this window and the ones that continue the same capture, so the
// stream blends into the capture's poses as well as its movement. (Measured anew every window,
// the gap never closes: the capture would lend its movement and never its poses.)
void ExemplarRetriever::blend_in(const WindowRequest& r, bool continued, float* rows) {
  ExemplarCursor& c = *r.cursor;
  const int T = r.frames;
  if (!continued) {
    c.offset.clear();
    int first_free = 0;
    while (first_free < T && r.known_mask[first_free]) ++first_free;
    const int p = first_free - 1;
    if (p < 0) return;  // nothing known before the free frames: start on the capture itself
    c.offset.resize(kRepDim);
    for (int j = 0; j < kRepDim; ++j)
      c.offset[j] = r.known[static_cast<long>(p) * kRepDim + j] - rows[static_cast<long>(p) * kRepDim + j];
    c.offset_frame = r.stream_frame + p;
  }
  if (c.offset.empty()) return;
  const double fade = std::pow(0.5, 1.0 / kAlignHalfLife);
  for (int f = 0; f < T; ++f) {
    if (r.known_mask[f]) continue;
    const float w = static_cast<float>(std::pow(fade, static_cast<double>(std::max<int64_t>(0, r.stream_frame + f - c.offset_frame))));
    if (w < 1e-4f) continue;
    float* out = rows + static_cast<long>(f) * kRepDim;
    for (int j = 0; j < kRepDim; ++j) out[j] += w * c.offset[j];
  }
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
  // A stream that followed a piece of capture last window goes on with it, its place moved on by
  // the frames the stream has: for at least kMinFollow frames (without searching), then while its
  // speech still ranks among the search's candidates' (no worse than the farthest of them). The
  // model then has one trajectory to follow; otherwise the search's pick takes over, blended in
  // (blend_in). Picking anew every live window (every 2 frames) tugged the new frames toward
  // another pose each time: 1.5-1.7x the capture's speed, jerk 4x (fold A, `motus_train.cv --live`).
  WindowMatch next{-1, 0, -1.0f};
  if (r.cursor && r.cursor->take >= 0 && r.cursor->take < static_cast<int>(lib_->takes().size()) &&
      lib_->takes()[r.cursor->take].speaker == speaker) {
    const int64_t start = r.cursor->library_frame + (r.stream_frame - r.cursor->stream_frame);
    if (start >= 0 && start <= std::numeric_limits<int>::max())
      next = {r.cursor->take, static_cast<int>(start),
              window_distance(lib_->index(MatchOn::Speech), q, r.cursor->take, static_cast<int>(start))};
  }
  const bool can_continue = next.distance >= 0.0f;
  bool continued = can_continue && r.stream_frame - r.cursor->picked_at < kMinFollow;
  std::vector<WindowMatch> found;
  if (!continued) {
    found = lib_->search(q);
    if (found.empty()) return false;
    continued = can_continue && next.distance <= found.back().distance;
  }
  const WindowMatch* best = continued ? &next : &found.front();
  // Continuity with the committed motion: squared difference on the known frames' joint
  // rotations (columns past the root's; a position in the room says nothing about the gesture),
  // in units of the speech distance's spread so neither term swamps the other.
  if (!continued && r.known && r.known_mask && found.size() > 1) {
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
  if (r.cursor) {
    ExemplarCursor& c = *r.cursor;
    if (!continued) c.picked_at = r.stream_frame;
    c.take = best->take;
    c.library_frame = best->start;
    c.stream_frame = r.stream_frame;
    if (r.known && r.known_mask) blend_in(r, continued, rows);
  } else if (r.known && r.known_mask) {
    align_to_known(r, rows);
  }
  for (size_t p = 0; p < part_names_.size(); ++p)
    parts[p] = std::find(take.parts.begin(), take.parts.end(), part_names_[p]) != take.parts.end() ? 1 : 0;
  return true;
}

namespace {
// The model's default retrieval where the library cannot serve it: every window is sampled
// without an exemplar, which is retrieval off to the byte.
class NoExemplars final : public ExemplarSource {
 public:
  bool retrieve(const WindowRequest&, float*, uint8_t*) const override { return false; }
};
}  // namespace

std::shared_ptr<const ExemplarSource> make_exemplars(const ModelConfig& model, bool live, const SamplerRequest& request,
                                                     const std::string& library_path, int identity,
                                                     const std::vector<std::string>& exclude) {
  const SamplerSettings s = resolve_sampler(&model, live, request);
  if (s.retrieval == Retrieval::Off) return nullptr;
  // Asked for (a flag, a field, an argument), retrieval that cannot run is an error; on by the
  // model's default, it steps aside with a note: a default must not break a render.
  const bool asked = request.retrieval.has_value();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(library_path, ec)) {
    if (asked) throw InputError(library_path, "no such motion library file");
    logger().warn("{}: no such motion library file; the model's default retrieval ({}) is off for this stream",
                  library_path.empty() ? "(none)" : library_path, retrieval_name(s.retrieval));
    return std::make_shared<NoExemplars>();
  }
  auto lib = Library::load_shared(library_path);
  std::vector<int> ex;
  for (const std::string& name : exclude) {
    const auto t = lib->takes_named(name);
    if (t.empty()) throw ArgumentError("exclude", " '" + name + "' names no take of this library", lib->path() + ": ");
    ex.insert(ex.end(), t.begin(), t.end());
  }
  auto ret = std::make_shared<ExemplarRetriever>(std::move(lib), model, std::move(ex));
  if (identity >= 0 && identity < static_cast<int>(model.identities.size())) {
    if (asked) {
      ret->check_identity(identity);
    } else if (!ret->has_speech(identity)) {
      logger().info("{}: no capture with speech of speaker '{}'; the model's default retrieval is off for it",
                    ret->library().path(), model.identities[identity]);
    }
  }
  return ret;
}

}  // namespace motus
