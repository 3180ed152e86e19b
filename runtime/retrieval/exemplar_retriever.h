// The motion library as the Generator's ExemplarSource (retrieval-augmented sampling, #32): per
// window, the nearest capture of the window's own identity by speech features, re-ranked by
// how well it continues the motion already committed (the window's known frames). One object per
// model; const and free of shared mutable state, so offline and live windows use it alike.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "runtime/model/exemplar_source.h"
#include "runtime/model/sampler_resolve.h"

namespace motus {

class Library;
struct ModelConfig;

class ExemplarRetriever final : public ExemplarSource {
 public:
  // `exclude`: take indices never retrieved (a held-out take and its mirror). Throws InputError
  // naming the library when its representation does not match the model's.
  ExemplarRetriever(std::shared_ptr<const Library> library, const ModelConfig& model, std::vector<int> exclude = {});
  bool retrieve(const WindowRequest& r, float* rows, uint8_t* parts) const override;
  // Throws InputError (naming the library) unless it has capture with speech of `identity`.
  void check_identity(int identity) const;
  bool has_speech(int identity) const { return has_speech_.at(identity); }
  const Library& library() const { return *lib_; }

  // Speech-nearest candidates re-ranked by continuity (distinct places, min_gap half a window).
  static constexpr int kCandidates = 8;
  // Frames over which the gap between known motion and its exemplar halves (align_to_known,
  // blend_in): set a priori. The fewest frames a stream follows one piece of capture before the
  // search may pick another: 4 s. An offline window follows one exemplar for its 9-10 s, and live
  // re-picking every half second (15 frames, the first design) kept it further from offline on
  // most figures. Chosen by the two-fold CV, live, among follows of 15, 30, 60, 120 and 270 frames
  // (training/HISTORY.md, Part 8): every one met the same 11 of 12 bars; 120 brought the most
  // figures within 10 % of offline (8 of 12, against 5 at 15).
  static constexpr double kAlignHalfLife = 10.0;
  static constexpr int kMinFollow = 120;

 private:
  static void align_to_known(const WindowRequest& r, float* rows);
  static void blend_in(const WindowRequest& r, bool continued, float* rows);
  std::shared_ptr<const Library> lib_;
  std::vector<std::string> identities_, part_names_;
  std::vector<int> exclude_;
  std::vector<bool> has_speech_;  // per model identity: speech capture outside exclude_
};

// What the front ends call: the exemplars for a resolved request, or null when its retrieval
// (the request's, else the model's default) is off. `library_path` is the resolved --library;
// `exclude` names takes or groups (InputError for one that names none). Retrieval the request
// asks for throws InputError when the library is missing or lacks the speaker; the model's
// default instead logs why and runs those windows without exemplars (the bytes of off).
std::shared_ptr<const ExemplarSource> make_exemplars(const ModelConfig& model, bool live, const SamplerRequest& request,
                                                     const std::string& library_path, int identity,
                                                     const std::vector<std::string>& exclude = {});

}  // namespace motus
