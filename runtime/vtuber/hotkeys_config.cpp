#include "runtime/model/sampler_limits.h"
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "runtime/error.h"
#include "runtime/vtuber/hotkeys.h"

namespace motus::vtuber {

std::vector<HotkeyAction> HotkeyConfig::lookup(HotkeyDevice device, int input) const {
  std::vector<HotkeyAction> out;
  for (const auto& b : bindings)
    if (b.device == device && b.input == input) out.push_back(b.action);
  return out;
}

HotkeyConfig parse_hotkey_config(const std::string& json_text, const std::string& source) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(source, std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object() || !doc.contains("bindings") || !doc["bindings"].is_array())
    throw InputError(source, "expected an object with a \"bindings\" array");
  HotkeyConfig cfg;
  int n = 0;
  for (const auto& b : doc["bindings"]) {
    const std::string where = "binding " + std::to_string(n++);
    auto bad = [&](const std::string& what) { return InputError(source, where + ": " + what); };
    if (!b.is_object()) throw bad("is not an object");
    for (const auto& [key, value] : b.items())
      if (key != "device" && key != "key" && key != "button" && key != "emotion" && key != "identity" &&
          key != "guidance" && key != "guidance_step")
        throw bad("unknown field \"" + key + "\"");
    HotkeyBinding hb;
    const std::string dev = b.value("device", "");
    if (dev == "streamdeck") {
      hb.device = HotkeyDevice::kStreamDeck;
      if (!b.contains("key") || !b["key"].is_number_integer() || b["key"].get<int>() < 0 || b["key"].get<int>() > 63)
        throw bad("a streamdeck binding needs \"key\": 0..63");
      hb.input = b["key"].get<int>();
    } else if (dev == "gamepad") {
      hb.device = HotkeyDevice::kGamepad;
      if (!b.contains("button") || !b["button"].is_number_integer() || b["button"].get<int>() < 1 ||
          b["button"].get<int>() > 128)
        throw bad("a gamepad binding needs \"button\": 1..128");
      hb.input = b["button"].get<int>();
    } else {
      throw bad("\"device\" must be \"streamdeck\" or \"gamepad\"");
    }
    auto text = [&](const char* k) -> std::optional<std::string> {
      if (!b.contains(k)) return std::nullopt;
      if (b[k].is_string()) return b[k].get<std::string>();
      if (b[k].is_number_integer()) return std::to_string(b[k].get<int>());
      throw bad(std::string("\"") + k + "\" must be a name or a number");
    };
    auto number = [&](const char* k) -> std::optional<float> {
      if (!b.contains(k)) return std::nullopt;
      if (!b[k].is_number()) throw bad(std::string("\"") + k + "\" must be a number");
      return b[k].get<float>();
    };
    hb.action.emotion = text("emotion");
    hb.action.identity = text("identity");
    hb.action.guidance = number("guidance");
    hb.action.guidance_step = number("guidance_step");
    if (hb.action.guidance && (*hb.action.guidance < 0 || *hb.action.guidance > kMaxGuidance))
      throw bad("\"guidance\" must be 0.." + std::to_string(static_cast<int>(kMaxGuidance)));
    if (!hb.action.emotion && !hb.action.identity && !hb.action.guidance && !hb.action.guidance_step)
      throw bad("binds nothing: give emotion, identity, guidance or guidance_step");
    cfg.bindings.push_back(std::move(hb));
  }
  return cfg;
}

HotkeyConfig load_hotkey_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open hotkey config");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_hotkey_config(ss.str(), path);
}

}  // namespace motus::vtuber
