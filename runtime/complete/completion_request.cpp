#include "runtime/complete/completion_request.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "runtime/complete/completion.h"
#include "runtime/error.h"

namespace motus {

namespace {

SpanEnd parse_end(const std::string& s, const std::string& whole, const std::string& option) {
  SpanEnd e;
  std::string num = s;
  if (!num.empty() && (num.back() == 'f' || num.back() == 's')) {
    e.frames = num.back() == 'f';
    num.pop_back();
  }
  char* end = nullptr;
  const double v = num.empty() ? NAN : std::strtod(num.c_str(), &end);
  if (num.empty() || end != num.c_str() + num.size() || !std::isfinite(v) || v < 0)
    throw ArgumentError(option, ": '" + whole + "' is not FROM-TO (seconds like 2.5-4, or frames like 75f-120f)");
  if (e.frames && v != std::floor(v)) throw ArgumentError(option, ": '" + whole + "': a frame index is a whole number");
  e.value = v;
  return e;
}

int to_frame(const SpanEnd& e, double fps) {
  return e.frames ? static_cast<int>(e.value) : static_cast<int>(std::lround(e.value * fps));
}

std::string fmt_seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f s", s);
  return buf;
}

}  // namespace

Span parse_span(const std::string& text, const std::string& option) {
  const size_t dash = text.find('-', 1);
  if (dash == std::string::npos)
    throw ArgumentError(option, ": '" + text + "' is not FROM-TO (seconds like 2.5-4, or frames like 75f-120f)");
  Span s;
  s.text = text;
  s.from = parse_end(text.substr(0, dash), text, option);
  s.to = parse_end(text.substr(dash + 1), text, option);
  return s;
}

PartMask parse_parts(const std::string& text, const std::string& option) {
  PartMask m{};
  bool any = false;
  size_t i = 0;
  while (i <= text.size()) {
    size_t j = text.find(',', i);
    if (j == std::string::npos) j = text.size();
    const std::string name = text.substr(i, j - i);
    i = j + 1;
    if (name.empty()) continue;
    const auto p = part_from_name(name);
    if (!p) {
      std::string all;
      for (int q = 0; q < kPartCount; ++q)
        if (part_has_channels(static_cast<Part>(q))) all += (all.empty() ? "" : ", ") + std::string(part_name(static_cast<Part>(q)));
      throw ArgumentError(option, ": no body part '" + name + "' (parts: " + all + ")");
    }
    if (!part_has_channels(*p)) throw ArgumentError(option, ": part '" + name + "' has no motion channels in this model");
    m[static_cast<int>(*p)] = true;
    any = true;
  }
  if (!any) throw ArgumentError(option, ": no part named");
  return m;
}

CompletionMask build_mask(const CompletionRequest& r, const MotionClip& clip, const std::string& source) {
  const double fps = clip.fps;
  const int Tin = clip.frames();
  if (!(r.extend_seconds >= 0)) throw ArgumentError("extend", ": must be >= 0 seconds");
  const int extra = static_cast<int>(std::lround(r.extend_seconds * fps));
  if (r.extend_seconds > 0 && extra < 1)
    throw ArgumentError("extend", ": shorter than one frame (1/" + std::to_string(static_cast<int>(fps)) + " s)");
  CompletionMask m;
  m.keep.assign(static_cast<size_t>(Tin + extra), kAllParts);
  const PartMask named = r.parts.value_or(kAllParts);
  std::string summary;
  auto add = [&](const std::string& s) { summary += (summary.empty() ? "" : ", ") + s; };
  for (const Span& s : r.fills) {
    const int a = to_frame(s.from, fps), b = to_frame(s.to, fps);
    const std::string clip_len = "the clip is " + fmt_seconds(Tin / fps) + ", " + std::to_string(Tin) + " frames";
    if (b <= a) throw ArgumentError("fill", " " + s.text + " is shorter than one frame", source + ": ");
    if (a >= Tin || b > Tin) throw ArgumentError("fill", " " + s.text + " is outside the clip (" + clip_len + ")", source + ": ");
    for (int f = a; f < b; ++f)
      for (int p = 0; p < kPartCount; ++p)
        if (named[p]) m.keep[f][p] = false;
    add("fill " + std::to_string(a) + "-" + std::to_string(b));
  }
  if (r.parts && r.fills.empty()) {
    for (int f = 0; f < Tin; ++f)
      for (int p = 0; p < kPartCount; ++p)
        if (named[p]) m.keep[f][p] = false;
  }
  if (r.parts) {
    std::string names;
    for (int p = 0; p < kPartCount; ++p)
      if (named[p]) names += (names.empty() ? "" : "+") + std::string(part_name(static_cast<Part>(p)));
    add("parts " + names);
  }
  if (r.auto_missing) {
    m.missing = missing_parts(clip);
    bool any = false;
    for (int p = 0; p < kPartCount; ++p)
      if (m.missing[p]) {
        any = true;
        for (int f = 0; f < Tin; ++f) m.keep[f][p] = false;
      }
    if (any) add("missing parts");
    else if (r.fills.empty() && !r.parts && extra == 0)
      throw ArgumentError("missing_parts", " auto found none missing)", source + ": nothing to do: every body part is there (");
  }
  for (int f = Tin; f < Tin + extra; ++f) m.keep[f] = PartMask{};
  if (extra > 0) add("extend " + std::to_string(extra) + " frames");
  // Only parts with channels count: regenerating nothing but the face would change nothing.
  bool generate = extra > 0;
  for (int f = 0; f < Tin && !generate; ++f)
    for (int p = 0; p < kPartCount; ++p)
      if (!m.keep[f][p] && part_has_channels(static_cast<Part>(p))) generate = true;
  if (!generate) throw InputError(source, "nothing to do: the request keeps every frame and part");
  m.summary = summary;
  return m;
}

}  // namespace motus
