// The hidapi side of the hotkeys: enumeration (hot-plug by periodic rescan), descriptor
// lookup, and a non-blocking read loop over every open device on one thread.
#include <hidapi/hidapi.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <set>

#include "runtime/logger.h"

#include "runtime/vtuber/hid_reports.h"
#include "runtime/vtuber/hotkeys.h"

namespace motus::vtuber {
namespace {

struct OpenDevice {
  std::string path;
  hid_device* handle = nullptr;
  HotkeyDevice kind = HotkeyDevice::kStreamDeck;
  const StreamDeckModel* deck = nullptr;
  GamepadLayout pad;
  std::vector<bool> state;
};

// hidraw exposes the descriptor the kernel read; hidapi 0.13 has no call for it.
std::optional<std::vector<uint8_t>> read_descriptor(const std::string& dev_path) {
  const auto slash = dev_path.rfind('/');
  if (slash == std::string::npos) return std::nullopt;
  std::ifstream in("/sys/class/hidraw/" + dev_path.substr(slash + 1) + "/device/report_descriptor", std::ios::binary);
  if (!in) return std::nullopt;
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

HotkeyReader::HotkeyReader(HotkeyConfig config, Callback on_action, double rescan_seconds)
    : config_(std::move(config)), on_action_(std::move(on_action)), rescan_seconds_(rescan_seconds) {
  thread_ = std::thread([this] { run(); });
}

HotkeyReader::~HotkeyReader() {
  stop_ = true;
  thread_.join();
}

HotkeyStats HotkeyReader::stats() const {
  return {presses_.load(), opened_.load(), lost_.load(), open_.load()};
}

void HotkeyReader::run() {
  if (hid_init() != 0) {
    logger().warn("hotkeys: hidapi failed to initialise; hotkeys are off");
    return;
  }
  std::vector<OpenDevice> devices;
  std::set<std::string> refused;  // paths we could not open (permissions): warn once
  auto last_scan = std::chrono::steady_clock::now() - std::chrono::hours(1);
  uint8_t buf[1024];
  uint64_t scans = 0;

  while (!stop_) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_scan >= std::chrono::duration<double>(rescan_seconds_)) {
      last_scan = now;
      hid_device_info* list = hid_enumerate(0, 0);
      for (hid_device_info* d = list; d; d = d->next) {
        const std::string path = d->path ? d->path : "";
        bool known = false;
        for (const auto& od : devices) known |= od.path == path;
        if (known || path.empty() || refused.count(path)) continue;
        OpenDevice od;
        od.path = path;
        if (d->vendor_id == kElgatoVendorId) {
          od.deck = find_stream_deck(d->product_id);
          if (!od.deck) continue;
          od.kind = HotkeyDevice::kStreamDeck;
        } else if (d->usage_page == 0x01 && (d->usage == 0x04 || d->usage == 0x05)) {
          const auto desc = read_descriptor(path);
          if (!desc) continue;
          try {
            od.pad = parse_gamepad_descriptor(desc->data(), desc->size(), path);
          } catch (const std::exception& e) {
            logger().warn("hotkeys: {}", e.what());
            refused.insert(path);
            continue;
          }
          if (od.pad.buttons.empty()) continue;
          od.kind = HotkeyDevice::kGamepad;
        } else {
          continue;
        }
        od.handle = hid_open_path(path.c_str());
        if (!od.handle) {
          logger().warn("hotkeys: cannot open {} ({}); see docs/vtuber.md for the udev rule", path,
                       od.deck ? od.deck->name : "gamepad");
          refused.insert(path);
          continue;
        }
        hid_set_nonblocking(od.handle, 1);
        logger().info("hotkeys: opened {} at {}", od.deck ? od.deck->name : "gamepad", path);
        devices.push_back(std::move(od));
        ++opened_;
      }
      hid_free_enumeration(list);
      // A refused device may get permissions later (udev rule installed): retry now and then.
      if (++scans % 30 == 0) refused.clear();
      open_ = static_cast<int>(devices.size());
    }

    bool any_input = false;
    for (auto it = devices.begin(); it != devices.end();) {
      const int n = hid_read(it->handle, buf, sizeof buf);
      if (n < 0) {  // unplugged or failed: forget it, a rescan reopens it when it is back
        logger().info("hotkeys: lost {}", it->path);
        hid_close(it->handle);
        it = devices.erase(it);
        ++lost_;
        open_ = static_cast<int>(devices.size());
        continue;
      }
      if (n > 0) {
        any_input = true;
        std::vector<bool> now;
        const bool ok = it->kind == HotkeyDevice::kStreamDeck
                            ? parse_stream_deck_report(*it->deck, buf, n, now)
                            : parse_gamepad_report(it->pad, buf, n, now);
        if (ok) {
          for (int i : newly_pressed(it->state, now)) {
            const int input = it->kind == HotkeyDevice::kStreamDeck ? i : i + 1;
            for (const auto& a : config_.lookup(it->kind, input)) {
              ++presses_;
              on_action_(a);
            }
          }
          it->state = std::move(now);
        }
      }
      ++it;
    }
    if (!any_input) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  for (auto& d : devices) hid_close(d.handle);
  hid_exit();
}

}  // namespace motus::vtuber
