// What a user asks `motus complete` for, as text (spans, part names, a length to extend by), and
// the per-frame, per-part keep mask it means for a given clip. Kept apart from the sampling so
// the rules (and their one-line errors) are tested without a model.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "runtime/motion/clip.h"

namespace motus {

// One end of a span: seconds, or a frame index when written with an `f` ("75f").
struct SpanEnd {
  double value = 0;
  bool frames = false;
};
struct Span {
  SpanEnd from, to;
  std::string text;  // as given, for error messages
};

// "2.5-4", "75f-120f", "1.5-120f". Throws ArgumentError naming `option` for anything else.
Span parse_span(const std::string& text, const std::string& option);
// "left_arm,right_hand": canonical LMM part names. Throws InputError for an unknown name, an
// empty list, or a part without motion channels (face).
PartMask parse_parts(const std::string& text, const std::string& option);

struct CompletionRequest {
  std::vector<Span> fills;        // in-betweening spans, [from, to)
  std::optional<PartMask> parts;  // restrict the regeneration to these parts
  double extend_seconds = 0;      // prediction past the end
  bool auto_missing = false;      // also generate the parts the source lacks, everywhere
};

struct CompletionMask {
  std::vector<PartMask> keep;  // per output frame (clip frames + extension): true = kept
  PartMask missing{};          // what auto_missing found
  std::string summary;         // "fill 60-90, extend 30 frames", for the log
};

// The mask for `clip` (at its own fps). Rules: each fill span regenerates [from, to) of the
// named parts (all parts when none are named); named parts without fills are regenerated over
// the whole clip; missing parts (auto) everywhere; extension frames entirely. Throws InputError
// naming `source` for a span outside the clip or shorter than one frame, and when nothing is
// left to generate.
CompletionMask build_mask(const CompletionRequest& request, const MotionClip& clip, const std::string& source);

}  // namespace motus
