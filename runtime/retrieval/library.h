// The conversational motion library (docs/library.md): real capture in the model's motion
// representation at kFeatureFps, its speech features where it has speech, per-take provenance,
// and the per-frame motion descriptors a window search reads. One safetensors file, loaded and
// checked as strictly as the model file: every problem is an InputError naming the file.
#pragma once
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "runtime/model/safetensors.h"
#include "runtime/retrieval/window_search.h"

namespace motus {

// Bumped whenever the file's layout or any stored value's definition changes.
inline constexpr int kLibraryFormatVersion = 1;

struct LibraryTake {
  std::string name;     // file stem, e.g. "2_scott_0_1_1"
  std::string group;    // takes that are one recording (a ZEGGS take and its mirror): excluded together
  std::string source;   // "beat2", "beat", "zeggs"
  std::string file;     // motion file, relative to the data folder it was built from
  std::string speech;   // speech file, relative likewise; empty when motion only
  std::string speaker;  // style identity, as the model names it ("beat2_scott", "zeggs_actress")
  std::string style;    // the release's style label ("neutral", ...)
  std::string licence;  // SPDX id: "CC-BY-NC-4.0", "CC-BY-NC-ND-4.0"
  std::vector<std::string> parts;  // body parts the capture has (skeleton.h part names)
  double source_fps = 0;           // the capture's own rate before resampling
  int frames = 0;                  // at kFeatureFps
  int64_t offset = 0;              // first row in `motion` and `index.motion`
  int64_t speech_offset = -1;      // first row in `speech`; -1: motion only
  bool has_speech() const { return speech_offset >= 0; }
};

class Library {
 public:
  static std::unique_ptr<Library> load(const std::string& path);
  // One loaded copy of a file for every user that reads it while any holds it (streams, as they
  // share one model's weights, and `motus eval` beside its pipeline); a file rewritten since is
  // loaded anew.
  static std::shared_ptr<const Library> load_shared(const std::string& path);
  // The same checks on a file already opened (SafetensorsFile::from_memory: the fuzzer).
  static std::unique_ptr<Library> from_file(SafetensorsFile file);

  const std::string& path() const { return file_.path(); }
  const std::vector<LibraryTake>& takes() const { return takes_; }
  int64_t frames() const { return frames_; }
  int64_t speech_frames() const { return speech_frames_; }
  // The sorted distinct speakers.
  std::vector<std::string> speakers() const;
  // Take indices whose name or group is `name` (a take and its mirror); empty when none.
  std::vector<int> takes_named(const std::string& name) const;
  // The take of `speaker` that holds this very speech (frames x kFeatureDim raw features), found
  // by content: a reference renamed or cut out of a take must not meet its own capture in an
  // evaluation's retrieval or baselines. -1 when none (or too short to tell, under 64 frames).
  int take_with_speech(const float* features, int frames, const std::string& speaker) const;

  std::span<const float> motion(int take) const;  // frames x kRepDim
  std::span<const float> speech(int take) const;  // frames x kFeatureDim; empty when motion only

  // The k nearest windows (window_search.h).
  std::vector<WindowMatch> search(const WindowQuery& q) const;
  const DescriptorIndex& index(MatchOn on) const { return on == MatchOn::Motion ? motion_index_ : speech_index_; }

  // Header fields for `motus library info`.
  const std::string& built_by() const { return built_by_; }
  const std::vector<std::string>& excluded() const { return excluded_; }

 private:
  explicit Library(SafetensorsFile f) : file_(std::move(f)) {}
  SafetensorsFile file_;
  std::vector<LibraryTake> takes_;
  int64_t frames_ = 0, speech_frames_ = 0;
  const float* motion_ = nullptr;
  const float* speech_ = nullptr;
  DescriptorIndex motion_index_, speech_index_;
  std::string built_by_;
  std::vector<std::string> excluded_;
};

}  // namespace motus
