// Live style hotkeys: a JSON file binds Stream Deck keys and gamepad buttons to emotion,
// identity and guidance changes; a reader thread polls hidapi, opens matching devices as they
// are plugged in, forgets them when they go away, and reports each press as an action. No
// device at all is a normal state, not an error.
//
// Config (docs/vtuber.md):
//   {"bindings": [
//     {"device": "streamdeck", "key": 0, "emotion": "happy"},
//     {"device": "gamepad", "button": 3, "identity": "beat2_scott"},
//     {"device": "gamepad", "button": 5, "guidance": 2.5},
//     {"device": "gamepad", "button": 6, "guidance_step": -0.5}]}
// Keys count from 0 left to right, top to bottom; gamepad buttons from 1 as the HID usage.
#pragma once
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace motus::vtuber {

enum class HotkeyDevice { kStreamDeck, kGamepad };

struct HotkeyAction {
  std::optional<std::string> emotion, identity;  // model table names (or numbers as text)
  std::optional<float> guidance;                  // absolute
  std::optional<float> guidance_step;             // relative
};

struct HotkeyBinding {
  HotkeyDevice device = HotkeyDevice::kStreamDeck;
  int input = 0;  // Stream Deck key (from 0) or gamepad button (from 1)
  HotkeyAction action;
};

struct HotkeyConfig {
  std::vector<HotkeyBinding> bindings;
  // The actions bound to one press (several bindings may share an input).
  std::vector<HotkeyAction> lookup(HotkeyDevice device, int input) const;
};

// Throws motus::InputError naming `source` (and the binding) on any malformed entry.
HotkeyConfig parse_hotkey_config(const std::string& json_text, const std::string& source);
HotkeyConfig load_hotkey_config(const std::string& path);

struct HotkeyStats {
  uint64_t presses = 0;       // bound presses delivered
  uint64_t devices_opened = 0;
  uint64_t devices_lost = 0;  // unplugged or read errors
  int devices_open = 0;
};

class HotkeyReader {
 public:
  using Callback = std::function<void(const HotkeyAction&)>;
  // Starts the reader thread. The callback runs on it; keep it short.
  HotkeyReader(HotkeyConfig config, Callback on_action, double rescan_seconds = 1.0);
  ~HotkeyReader();  // stops and joins, closes devices
  HotkeyReader(const HotkeyReader&) = delete;
  HotkeyReader& operator=(const HotkeyReader&) = delete;
  HotkeyStats stats() const;

 private:
  void run();

  HotkeyConfig config_;
  Callback on_action_;
  double rescan_seconds_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> presses_{0}, opened_{0}, lost_{0};
  std::atomic<int> open_{0};
  std::thread thread_;
};

}  // namespace motus::vtuber
