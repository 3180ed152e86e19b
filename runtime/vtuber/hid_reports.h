// Input-report parsing for the hotkey devices, free of any I/O so recorded reports test it:
// Stream Deck key reports (layout per model) and generic HID gamepad buttons (located through
// the device's HID report descriptor).
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace motus::vtuber {

constexpr uint16_t kElgatoVendorId = 0x0fd9;

// Key reports: byte 0 is report id 0x01. First-generation decks (Original v1, Mini) put one
// byte per key right after it; the later ones (Original v2, MK.2, XL, Plus, Pedal, Neo) have a
// 3-byte header (event type, key count little-endian) and the keys from byte 4. The Original
// v1 reports each row right to left; motus numbers keys left to right, top to bottom.
struct StreamDeckModel {
  uint16_t product_id;
  const char* name;
  int keys, cols;
  int key_offset;   // index of the first key byte in the input report
  bool mirrored;    // key columns reported right to left
};

const StreamDeckModel* find_stream_deck(uint16_t product_id);  // nullptr if unknown
const std::vector<StreamDeckModel>& stream_deck_models();

// Key states (true = held), numbered left to right, top to bottom; false when the report is
// not a key report (a Plus dial or touch event, another report id, or too short).
bool parse_stream_deck_report(const StreamDeckModel& model, const uint8_t* report, size_t size,
                              std::vector<bool>& keys);

// One run of button bits in an input report, from the report descriptor.
struct ButtonField {
  uint8_t report_id = 0;   // 0 when the device uses no report ids
  uint32_t bit_offset = 0; // from the start of the report data (after the id byte, if any)
  uint16_t first_button = 1;  // HID Button usage of the first bit (1 = button 1)
  uint16_t count = 0;
  uint8_t bits = 1;        // bits per button (1 in every pad seen; > 1 reads non-zero as held)
};

struct GamepadLayout {
  bool is_gamepad = false;  // a Generic Desktop Joystick (0x04) or Game Pad (0x05) collection
  bool report_ids = false;
  std::vector<ButtonField> buttons;
  int button_count() const;  // highest button number
};

// Parses a HID report descriptor (HID 1.11, 6.2.2); throws motus::InputError naming `source`
// on a truncated or malformed descriptor.
GamepadLayout parse_gamepad_descriptor(const uint8_t* desc, size_t size, const std::string& source);

// Button states (index 0 = button 1); false when the report carries no buttons (another id).
bool parse_gamepad_report(const GamepadLayout& layout, const uint8_t* report, size_t size,
                          std::vector<bool>& buttons);

// Rising edges between two states: the indices pressed in `now` but not in `before`.
std::vector<int> newly_pressed(const std::vector<bool>& before, const std::vector<bool>& now);

}  // namespace motus::vtuber
