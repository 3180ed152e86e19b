// `motus devices`: the microphones PortAudio can open, by index and name (for `--mic`).
#include "cli.h"
#include "runtime/io/audio_io.h"

#include <cstdio>

namespace {
motus::cli::Command devices_cmd("devices", [](CLI::App& app) {
  app.description("List audio input devices (choose one by index or by part of its name)");
  return []() {
    const auto devs = motus::list_input_devices();
    if (devs.empty()) {
#ifdef _WIN32
      std::printf("no audio input devices found (WASAPI lists none: plug in or enable a microphone under Settings > "
                  "System > Sound > Input); or use --audio FILE --realtime\n");
      return static_cast<int>(motus::cli::kOk);
#endif
      std::printf("no audio input devices found (this machine has no sound card); use --audio FILE, or pipe raw "
                  "PCM: arecord -f S16_LE -r 16000 -c 1 -t raw | motus ... --audio - --format s16le --rate 16000\n");
      return static_cast<int>(motus::cli::kOk);
    }
    std::printf("%5s  %-40s %-12s %8s %9s\n", "index", "name", "host api", "channels", "rate Hz");
    for (const auto& d : devs)
      std::printf("%5d%s %-40s %-12s %8d %9.0f\n", d.index, d.is_default_input ? "*" : " ", d.name.c_str(),
                  d.host_api.c_str(), d.max_input_channels, d.default_rate);
    std::printf("(* = default input)\n");
    return static_cast<int>(motus::cli::kOk);
  };
});
}  // namespace
