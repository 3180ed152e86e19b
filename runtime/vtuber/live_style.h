// The live style a streamer changes while talking: emotion, identity and guidance, from
// hotkeys (Stream Deck, gamepad), window keys or a host. Every source goes through one object
// so concurrent changes (the hotkey thread, the window thread) see one consistent style and a
// guidance step adds to the weight really in use.
#pragma once
#include <mutex>
#include <string>

#include "runtime/stream/pipeline.h"
#include "runtime/vtuber/hotkeys.h"

namespace motus::vtuber {

class LiveStyle {
 public:
  // Starts from the pipeline's current style (`emotion`, `identity`: what it was given).
  LiveStyle(Pipeline& pipeline, int emotion, int identity);

  // Resolves every name in `config` against the model's tables now, so a typo fails at start
  // with an InputError naming `source` and the binding, not later on a key press.
  void check(const HotkeyConfig& config, const std::string& source) const;

  // Applies one action from the next window on (names through the model's tables; a
  // guidance step is clamped to 0..Pipeline::kMaxGuidance). Returns a short description for
  // the log. Throws InputError for a name the model lacks.
  std::string apply(const HotkeyAction& action);
  void set_emotion(int emotion);

  int emotion() const;
  int identity() const;

 private:
  Pipeline& p_;
  mutable std::mutex mu_;
  int emotion_, identity_;
};

}  // namespace motus::vtuber
