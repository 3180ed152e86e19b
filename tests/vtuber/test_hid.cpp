// Hotkey report parsing from byte-exact reports in each Stream Deck layout and a gamepad HID
// report descriptor, plus the config file and the reader's no-device path.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "runtime/error.h"
#include "runtime/vtuber/hid_reports.h"
#include "runtime/vtuber/hotkeys.h"

namespace motus::vtuber {
namespace {

std::vector<int> held(const std::vector<bool>& keys) {
  std::vector<int> out;
  for (size_t i = 0; i < keys.size(); ++i)
    if (keys[i]) out.push_back(static_cast<int>(i));
  return out;
}

TEST(StreamDeck, OriginalV1ReportsRowsRightToLeft) {
  const auto* m = find_stream_deck(0x0060);
  ASSERT_NE(m, nullptr);
  // Report id, then 15 key bytes; byte 1 is the top row's rightmost key.
  std::vector<uint8_t> r(17, 0);
  r[0] = 0x01;
  r[1 + 0] = 1;   // top-right  -> key 4
  r[1 + 9] = 1;   // 2nd row, leftmost -> key 5
  std::vector<bool> keys;
  ASSERT_TRUE(parse_stream_deck_report(*m, r.data(), r.size(), keys));
  EXPECT_EQ(held(keys), (std::vector<int>{4, 5}));
}

TEST(StreamDeck, MiniKeysFollowTheId) {
  const auto* m = find_stream_deck(0x0063);
  ASSERT_NE(m, nullptr);
  const uint8_t r[] = {0x01, 0, 0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  std::vector<bool> keys;
  ASSERT_TRUE(parse_stream_deck_report(*m, r, sizeof r, keys));
  EXPECT_EQ(keys.size(), 6u);
  EXPECT_EQ(held(keys), (std::vector<int>{2, 5}));
}

TEST(StreamDeck, SecondGenerationHeaderThenKeys) {
  for (uint16_t pid : {0x0080, 0x006d, 0x006c, 0x008f}) {
    const auto* m = find_stream_deck(pid);
    ASSERT_NE(m, nullptr) << pid;
    std::vector<uint8_t> r(512, 0);
    r[0] = 0x01;
    r[1] = 0x00;
    r[2] = static_cast<uint8_t>(m->keys);  // key count, little-endian
    r[4 + 0] = 1;
    r[4 + m->keys - 1] = 1;
    std::vector<bool> keys;
    ASSERT_TRUE(parse_stream_deck_report(*m, r.data(), r.size(), keys)) << m->name;
    EXPECT_EQ(held(keys), (std::vector<int>{0, m->keys - 1})) << m->name;
  }
}

TEST(StreamDeck, PlusDialAndTouchEventsAreNotKeys) {
  const auto* m = find_stream_deck(0x0084);
  ASSERT_NE(m, nullptr);
  std::vector<uint8_t> dial(14, 0);
  dial[0] = 0x01;
  dial[1] = 0x03;  // dial event
  dial[4] = 0x01;
  std::vector<bool> keys;
  EXPECT_FALSE(parse_stream_deck_report(*m, dial.data(), dial.size(), keys));
  const uint8_t short_report[] = {0x01, 0x00, 0x08};
  EXPECT_FALSE(parse_stream_deck_report(*m, short_report, sizeof short_report, keys));
  EXPECT_EQ(find_stream_deck(0x1234), nullptr);
}

// A gamepad descriptor in the common shape: report id 1, 12 buttons + 4 bits padding, a hat
// switch + padding, four 8-bit axes; report id 2 a vendor feature.
const uint8_t kPadDescriptor[] = {
    0x05, 0x01,        // Usage Page (Generic Desktop)
    0x09, 0x05,        // Usage (Game Pad)
    0xA1, 0x01,        // Collection (Application)
    0x85, 0x01,        //   Report ID 1
    0x05, 0x09,        //   Usage Page (Button)
    0x19, 0x01,        //   Usage Minimum (1)
    0x29, 0x0C,        //   Usage Maximum (12)
    0x15, 0x00,        //   Logical Minimum (0)
    0x25, 0x01,        //   Logical Maximum (1)
    0x75, 0x01,        //   Report Size (1)
    0x95, 0x0C,        //   Report Count (12)
    0x81, 0x02,        //   Input (Data, Var, Abs)
    0x95, 0x04,        //   Report Count (4)
    0x81, 0x03,        //   Input (Const) padding
    0x05, 0x01,        //   Usage Page (Generic Desktop)
    0x09, 0x39,        //   Usage (Hat switch)
    0x25, 0x07,        //   Logical Maximum (7)
    0x75, 0x04,        //   Report Size (4)
    0x95, 0x01,        //   Report Count (1)
    0x81, 0x42,        //   Input (Data, Var, Abs, Null)
    0x95, 0x01,        //   Report Count (1)
    0x81, 0x03,        //   Input (Const)
    0x09, 0x30, 0x09, 0x31, 0x09, 0x32, 0x09, 0x35,  // X Y Z Rz
    0x26, 0xFF, 0x00,  //   Logical Maximum (255)
    0x75, 0x08,        //   Report Size (8)
    0x95, 0x04,        //   Report Count (4)
    0x81, 0x02,        //   Input (Data, Var, Abs)
    0x85, 0x02,        //   Report ID 2
    0x06, 0x00, 0xFF,  //   Usage Page (Vendor)
    0x09, 0x01,        //   Usage (1)
    0x95, 0x08,        //   Report Count (8)
    0xB1, 0x02,        //   Feature
    0xC0,              // End Collection
};

TEST(Gamepad, DescriptorLocatesButtons) {
  const auto layout = parse_gamepad_descriptor(kPadDescriptor, sizeof kPadDescriptor, "pad");
  EXPECT_TRUE(layout.is_gamepad);
  EXPECT_TRUE(layout.report_ids);
  ASSERT_EQ(layout.buttons.size(), 1u);
  EXPECT_EQ(layout.buttons[0].report_id, 1);
  EXPECT_EQ(layout.buttons[0].bit_offset, 0u);
  EXPECT_EQ(layout.buttons[0].count, 12);
  EXPECT_EQ(layout.button_count(), 12);
}

TEST(Gamepad, ReportGivesButtonStatesAndEdges) {
  const auto layout = parse_gamepad_descriptor(kPadDescriptor, sizeof kPadDescriptor, "pad");
  // id 1; buttons 1 and 10 held (bits 0 and 9); hat = 8 (null); axes centred.
  const uint8_t r1[] = {0x01, 0x01, 0x02, 0x08, 0x80, 0x80, 0x80, 0x80};
  std::vector<bool> a, b;
  ASSERT_TRUE(parse_gamepad_report(layout, r1, sizeof r1, a));
  EXPECT_EQ(held(a), (std::vector<int>{0, 9}));
  // Next report: button 10 released, button 12 pressed (bit 11), hat and axes move.
  const uint8_t r2[] = {0x01, 0x01, 0x08, 0x02, 0x00, 0xFF, 0x80, 0x80};
  ASSERT_TRUE(parse_gamepad_report(layout, r2, sizeof r2, b));
  EXPECT_EQ(held(b), (std::vector<int>{0, 11}));
  EXPECT_EQ(newly_pressed(a, b), (std::vector<int>{11}));
  // Another report id carries no buttons.
  const uint8_t r3[] = {0x02, 0xFF, 0xFF};
  EXPECT_FALSE(parse_gamepad_report(layout, r3, sizeof r3, b));
}

TEST(Gamepad, MalformedDescriptorsAreInputErrors) {
  const uint8_t truncated[] = {0x05, 0x01, 0x09};
  EXPECT_THROW(parse_gamepad_descriptor(truncated, sizeof truncated, "pad"), InputError);
  const uint8_t unbalanced[] = {0xC0};
  EXPECT_THROW(parse_gamepad_descriptor(unbalanced, sizeof unbalanced, "pad"), InputError);
  const uint8_t open[] = {0xA1, 0x01};
  EXPECT_THROW(parse_gamepad_descriptor(open, sizeof open, "pad"), InputError);
  const uint8_t pop[] = {0xB4};
  EXPECT_THROW(parse_gamepad_descriptor(pop, sizeof pop, "pad"), InputError);
}

TEST(Gamepad, NoReportIdsMeansDataFromByteZero) {
  const uint8_t desc[] = {0x05, 0x01, 0x09, 0x04, 0xA1, 0x01, 0x05, 0x09, 0x19, 0x01, 0x29, 0x08,
                          0x75, 0x01, 0x95, 0x08, 0x81, 0x02, 0xC0};
  const auto layout = parse_gamepad_descriptor(desc, sizeof desc, "joystick");
  EXPECT_TRUE(layout.is_gamepad);
  EXPECT_FALSE(layout.report_ids);
  const uint8_t r[] = {0x84};
  std::vector<bool> s;
  ASSERT_TRUE(parse_gamepad_report(layout, r, sizeof r, s));
  EXPECT_EQ(held(s), (std::vector<int>{2, 7}));
}

TEST(HotkeyConfig, ParsesBindings) {
  const auto cfg = parse_hotkey_config(R"({"bindings": [
      {"device": "streamdeck", "key": 0, "emotion": "happy"},
      {"device": "streamdeck", "key": 0, "identity": 2},
      {"device": "gamepad", "button": 5, "guidance": 2.5},
      {"device": "gamepad", "button": 6, "guidance_step": -0.5}]})", "hk.json");
  ASSERT_EQ(cfg.bindings.size(), 4u);
  const auto k0 = cfg.lookup(HotkeyDevice::kStreamDeck, 0);
  ASSERT_EQ(k0.size(), 2u);
  EXPECT_EQ(*k0[0].emotion, "happy");
  EXPECT_EQ(*k0[1].identity, "2");
  EXPECT_FLOAT_EQ(*cfg.lookup(HotkeyDevice::kGamepad, 5)[0].guidance, 2.5f);
  EXPECT_FLOAT_EQ(*cfg.lookup(HotkeyDevice::kGamepad, 6)[0].guidance_step, -0.5f);
  EXPECT_TRUE(cfg.lookup(HotkeyDevice::kGamepad, 1).empty());
}

TEST(HotkeyConfig, BadConfigsNameTheProblem) {
  auto msg = [](const std::string& text) {
    try {
      parse_hotkey_config(text, "hk.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg("{").find("hk.json: not valid JSON"), std::string::npos);
  EXPECT_NE(msg(R"({"bindings": [{"device": "mouse", "key": 1, "emotion": "x"}]})").find("binding 0"), std::string::npos);
  EXPECT_NE(msg(R"({"bindings": [{"device": "gamepad", "button": 0, "emotion": "x"}]})").find("1..128"), std::string::npos);
  EXPECT_NE(msg(R"({"bindings": [{"device": "gamepad", "button": 1}]})").find("binds nothing"), std::string::npos);
  EXPECT_NE(msg(R"({"bindings": [{"device": "gamepad", "button": 1, "emotoin": "x"}]})").find("unknown field"), std::string::npos);
  EXPECT_THROW(load_hotkey_config("/nonexistent/hk.json"), InputError);
}

TEST(HotkeyReader, RunsAndStopsWithWhateverDevicesExist) {
  // Real hidapi: on a machine without hotkey devices nothing opens and nothing fires; with one
  // plugged in it opens. Either way the thread starts, scans and joins.
  std::atomic<int> fired{0};
  HotkeyReader reader(parse_hotkey_config(R"({"bindings": [{"device": "gamepad", "button": 1, "emotion": "x"}]})", "t"),
                      [&](const HotkeyAction&) { ++fired; }, 0.05);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto s = reader.stats();
  EXPECT_EQ(s.devices_open, static_cast<int>(s.devices_opened - s.devices_lost));
  EXPECT_EQ(static_cast<uint64_t>(fired.load()), s.presses);
}

}  // namespace
}  // namespace motus::vtuber
