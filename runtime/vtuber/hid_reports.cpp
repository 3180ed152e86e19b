#include "runtime/vtuber/hid_reports.h"

#include <algorithm>

#include "runtime/error.h"

namespace motus::vtuber {

const std::vector<StreamDeckModel>& stream_deck_models() {
  static const std::vector<StreamDeckModel> models = {
      {0x0060, "Stream Deck Original", 15, 5, 1, true},
      {0x0063, "Stream Deck Mini", 6, 3, 1, false},
      {0x0090, "Stream Deck Mini (v2)", 6, 3, 1, false},
      {0x006d, "Stream Deck Original (v2)", 15, 5, 4, false},
      {0x0080, "Stream Deck MK.2", 15, 5, 4, false},
      {0x00a5, "Stream Deck MK.2 (scissor keys)", 15, 5, 4, false},
      {0x006c, "Stream Deck XL", 32, 8, 4, false},
      {0x008f, "Stream Deck XL (v2)", 32, 8, 4, false},
      {0x0084, "Stream Deck +", 8, 4, 4, false},
      {0x0086, "Stream Deck Pedal", 3, 3, 4, false},
      {0x009a, "Stream Deck Neo", 8, 4, 4, false},
  };
  return models;
}

const StreamDeckModel* find_stream_deck(uint16_t product_id) {
  for (const auto& m : stream_deck_models())
    if (m.product_id == product_id) return &m;
  return nullptr;
}

bool parse_stream_deck_report(const StreamDeckModel& model, const uint8_t* report, size_t size,
                              std::vector<bool>& keys) {
  if (size < static_cast<size_t>(model.key_offset + model.keys) || report[0] != 0x01) return false;
  // Later decks: byte 1 is the event type (0 = keys; the + also sends 2 = touch, 3 = dials).
  if (model.key_offset == 4 && report[1] != 0x00) return false;
  keys.assign(model.keys, false);
  for (int i = 0; i < model.keys; ++i) {
    int key = i;
    if (model.mirrored) {
      const int col = i % model.cols;
      key = i - col + (model.cols - 1 - col);
    }
    keys[key] = report[model.key_offset + i] != 0;
  }
  return true;
}

int GamepadLayout::button_count() const {
  int n = 0;
  for (const auto& f : buttons) n = std::max(n, f.first_button + f.count - 1);
  return n;
}

namespace {

struct Globals {
  uint32_t usage_page = 0, report_size = 0, report_count = 0;
  uint8_t report_id = 0;
};

}  // namespace

GamepadLayout parse_gamepad_descriptor(const uint8_t* desc, size_t size, const std::string& source) {
  GamepadLayout layout;
  Globals g;
  std::vector<Globals> stack;
  std::vector<uint32_t> usages;  // local usages (page in the high half when given 4 bytes)
  uint32_t usage_min = 0, usage_max = 0;
  bool have_min = false, have_max = false;
  std::vector<std::pair<uint8_t, uint32_t>> bit_pos;  // per report id: input bits so far
  int depth = 0;

  auto bits_for = [&](uint8_t id) -> uint32_t& {
    for (auto& [rid, bits] : bit_pos)
      if (rid == id) return bits;
    bit_pos.push_back({id, 0});
    return bit_pos.back().second;
  };

  for (size_t i = 0; i < size;) {
    const uint8_t prefix = desc[i];
    if (prefix == 0xFE) {  // long item: skip (none are defined for input layouts)
      if (i + 2 >= size) throw InputError(source, "HID report descriptor truncated in a long item");
      i += 3 + desc[i + 1];
      continue;
    }
    const size_t len = (prefix & 3) == 3 ? 4 : (prefix & 3);
    if (i + 1 + len > size) throw InputError(source, "HID report descriptor truncated at byte " + std::to_string(i));
    uint32_t v = 0;
    for (size_t k = 0; k < len; ++k) v |= uint32_t(desc[i + 1 + k]) << (8 * k);
    const int type = (prefix >> 2) & 3, tag = prefix >> 4;
    i += 1 + len;
    if (type == 1) {  // global
      switch (tag) {
        case 0: g.usage_page = v; break;
        case 7: g.report_size = v; break;
        case 8:
          if (v == 0 || v > 255) throw InputError(source, "HID report descriptor has report id " + std::to_string(v));
          g.report_id = static_cast<uint8_t>(v);
          layout.report_ids = true;
          break;
        case 9: g.report_count = v; break;
        case 10: stack.push_back(g); break;
        case 11:
          if (stack.empty()) throw InputError(source, "HID report descriptor pops an empty global stack");
          g = stack.back();
          stack.pop_back();
          break;
        default: break;
      }
    } else if (type == 2) {  // local
      switch (tag) {
        case 0: usages.push_back(len == 4 ? v : (g.usage_page << 16) | v); break;
        case 1: usage_min = v; have_min = true; break;
        case 2: usage_max = v; have_max = true; break;
        default: break;
      }
    } else if (type == 0) {  // main
      if (tag == 10) {  // collection
        ++depth;
        // An application collection of Generic Desktop Joystick or Game Pad.
        if (v == 1)
          for (uint32_t u : usages)
            if (u == 0x00010004u || u == 0x00010005u) layout.is_gamepad = true;
      } else if (tag == 12) {
        if (--depth < 0) throw InputError(source, "HID report descriptor closes a collection it never opened");
      } else if (tag == 8) {  // input
        if (g.report_size > 32 || g.report_count > 4096)
          throw InputError(source, "HID report descriptor has an input field of " + std::to_string(g.report_size) +
                                       " x " + std::to_string(g.report_count) + " bits");
        uint32_t& pos = bits_for(g.report_id);
        const bool constant = v & 1, variable = v & 2;
        if (g.usage_page == 0x09 && !constant && variable && g.report_size >= 1) {
          ButtonField f;
          f.report_id = g.report_id;
          f.bit_offset = pos;
          f.first_button = static_cast<uint16_t>(have_min ? usage_min : (usages.empty() ? 1 : (usages[0] & 0xFFFF)));
          f.count = static_cast<uint16_t>(g.report_count);
          f.bits = static_cast<uint8_t>(g.report_size);
          if (have_min && have_max && usage_max >= usage_min)
            f.count = static_cast<uint16_t>(std::min<uint32_t>(g.report_count, usage_max - usage_min + 1));
          if (f.count > 0) layout.buttons.push_back(f);
        }
        pos += g.report_size * g.report_count;
      }
      usages.clear();
      have_min = have_max = false;
    }
  }
  if (depth != 0) throw InputError(source, "HID report descriptor leaves a collection open");
  return layout;
}

bool parse_gamepad_report(const GamepadLayout& layout, const uint8_t* report, size_t size,
                          std::vector<bool>& buttons) {
  if (size == 0) return false;
  const uint8_t id = layout.report_ids ? report[0] : 0;
  const uint8_t* data = layout.report_ids ? report + 1 : report;
  const size_t data_bits = (layout.report_ids ? size - 1 : size) * 8;
  bool any = false;
  buttons.assign(layout.button_count(), false);
  for (const auto& f : layout.buttons) {
    if (f.report_id != id) continue;
    for (uint32_t b = 0; b < f.count; ++b) {
      const uint32_t bit = f.bit_offset + b * f.bits;
      if (bit + f.bits > data_bits) break;  // short report: the rest reads as released
      bool held = false;
      for (uint32_t k = 0; k < f.bits; ++k) held |= (data[(bit + k) / 8] >> ((bit + k) % 8)) & 1;
      const int index = f.first_button + static_cast<int>(b) - 1;
      if (index >= 0) buttons[index] = held;
    }
    any = true;
  }
  return any;
}

std::vector<int> newly_pressed(const std::vector<bool>& before, const std::vector<bool>& now) {
  std::vector<int> out;
  for (size_t i = 0; i < now.size(); ++i)
    if (now[i] && (i >= before.size() || !before[i])) out.push_back(static_cast<int>(i));
  return out;
}

}  // namespace motus::vtuber
