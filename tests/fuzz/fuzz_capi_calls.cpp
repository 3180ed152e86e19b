// Fuzzes libmotus's C boundary the way a careless host would use it: random parameters, PCM
// with NaN / Inf / huge values at odd rates and chunk sizes, and the calls in random order
// (feed, poll, finish, style, guidance, smoothing, stats, name lookups), in live and offline
// mode, on the tiny model in tests/data. Any status is fine; a crash, an abort (an exception
// or a signal crossing the boundary), a sanitizer report, a leak, a hang or a non-finite pose
// is a bug.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "include/motus.h"

namespace {

struct Bytes {
  const uint8_t* p;
  size_t n;
  uint8_t u8() { return n ? (--n, *p++) : 0; }
  uint16_t u16() { return static_cast<uint16_t>(u8() | u8() << 8); }
  float f32() {
    uint32_t v = static_cast<uint32_t>(u16()) | static_cast<uint32_t>(u16()) << 16;
    float f;
    std::memcpy(&f, &v, sizeof f);
    return f;
  }
};

// Mostly speech-like values, with every kind of value no microphone produces mixed in.
float sample(uint8_t b) {
  switch (b) {
    case 0xff: return std::numeric_limits<float>::quiet_NaN();
    case 0xfe: return std::numeric_limits<float>::infinity();
    case 0xfd: return -std::numeric_limits<float>::infinity();
    case 0xfc: return 3e38f;
    case 0xfb: return -1e20f;
    case 0xfa: return std::numeric_limits<float>::denorm_min();
    default: return (static_cast<float>(b) - 128.0f) / 128.0f;
  }
}

int pick_rate(Bytes& in) {
  static const int rates[] = {16000, 48000, 44100, 8000, 22050, 192000, 7999, 0, -16000, 192001};
  const uint8_t r = in.u8();
  return r < 200 ? rates[r % 10] : static_cast<int>(in.u16()) * 4;
}

void check_pose(const motus_pose& p) {
  bool ok = std::isfinite(p.time);
  for (float v : p.root_position) ok = ok && std::isfinite(v);
  for (const auto& q : p.rotations)
    for (float v : q) ok = ok && std::isfinite(v);
  if (!ok) __builtin_trap();  // the boundary handed out a pose a host cannot use
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string model = std::string(MOTUS_SOURCE_DIR) + "/tests/data/stream_tiny_random.safetensors";
  Bytes in{data, size};
  motus_params p = motus_default_params();
  const uint8_t flags = in.u8();
  p.mode = flags & 1 ? MOTUS_MODE_OFFLINE : MOTUS_MODE_LIVE;
  p.threads = 1 + ((flags >> 1) & 1);
  p.sampler_steps = 1 + ((flags >> 2) & 1);
  p.space = flags & 8 ? MOTUS_SPACE_CANONICAL : MOTUS_SPACE_UNITY;
  if (flags & 16) p.emotion = static_cast<int8_t>(in.u8());
  if (flags & 32) p.guidance = in.f32();
  if (flags & 64) p.seed = in.u16();
  // The model loaded once and shared (as a host with several streams would); the stream holds
  // it, so the fuzzer's reference can go first or last.
  static motus_model* shared = [] {
    motus_model* m = nullptr;
    return motus_model_load(model.c_str(), &m) == MOTUS_OK ? m : nullptr;
  }();
  if (!shared) return 0;
  if (flags & 128) p.size = in.u16();  // sizes a host might pass: too small, an older struct, garbage
  motus_stream* ctx = nullptr;
  if (motus_stream_create(shared, &p, &ctx) != MOTUS_OK) {
    (void)motus_last_error(nullptr);
    return 0;
  }
  // Bounded work: live mode publishes in real time, so it gets little audio (finish waits for
  // the last pose); offline generates on this thread.
  const size_t budget = p.mode == MOTUS_MODE_LIVE ? 6000 : 80000;
  size_t fed = 0;
  std::vector<float> pcm;
  motus_pose pose;
  for (int op = 0; op < 48 && in.n > 0; ++op) {
    switch (in.u8() % 10) {
      case 0: {
        const int rate = pick_rate(in);
        const size_t count = std::min<size_t>(in.u16() % 3000, budget - std::min(budget, fed));
        pcm.resize(count);
        for (float& s : pcm) s = sample(in.u8());
        const bool null_ptr = (in.u8() & 15) == 0;
        if (motus_stream_feed_audio(ctx, null_ptr ? nullptr : pcm.data(), count, rate) == MOTUS_OK) fed += count;
        break;
      }
      case 1: {
        const uint8_t k = in.u8();
        const double now = k == 0 ? std::nan("") : k < 64 ? -1.0 : k * 0.05;
        if (motus_stream_poll_pose(ctx, now, k == 1 ? nullptr : &pose) == MOTUS_OK) check_pose(pose);
        break;
      }
      case 2:
        (void)motus_stream_finish(ctx);
        while (motus_stream_poll_pose(ctx, -1.0, &pose) == MOTUS_OK) check_pose(pose);
        break;
      case 3: (void)motus_stream_set_style(ctx, static_cast<int8_t>(in.u8()), static_cast<int8_t>(in.u8())); break;
      case 4: (void)motus_stream_set_guidance(ctx, in.f32()); break;
      case 5: (void)motus_stream_set_smoothing(ctx, in.f32()); break;
      case 6: {
        motus_stats st{};
        st.size = in.u8() & 2 ? sizeof st : in.u16();
        (void)motus_stream_get_stats(ctx, in.u8() & 1 ? &st : nullptr);
        float f;
        (void)motus_stream_get_guidance(ctx, in.u8() & 1 ? &f : nullptr);
        (void)motus_stream_get_smoothing(ctx, &f);
        break;
      }
      case 7: {
        char name[16] = {};
        for (int i = 0; i < 15; ++i) name[i] = static_cast<char>(in.u8());
        (void)motus_model_emotion_index(shared, in.u8() & 1 ? name : nullptr);
        (void)motus_model_identity_index(shared, name);
        break;
      }
      case 8: (void)std::strlen(motus_last_error(ctx)); break;
      case 9: {
        // The gaze of the last polled pose: any size the host claims, NULL, before any pose.
        motus_gaze g{};
        g.size = in.u8() & 2 ? sizeof g : in.u16();
        if (motus_stream_get_gaze(ctx, in.u8() & 1 ? &g : nullptr) == MOTUS_OK && g.size == sizeof g) {
          if (!std::isfinite(g.yaw_deg) || !std::isfinite(g.pitch_deg)) __builtin_trap();
          for (float w : g.look)
            if (!(w >= 0.0f && w <= 1.0f)) __builtin_trap();
        }
        (void)motus_look_name(static_cast<int8_t>(in.u8()));
        (void)motus_look_name_vrm1(static_cast<int8_t>(in.u8()));
        break;
      }
    }
  }
  motus_stream_free(ctx);  // with or without finish, with threads running
  return 0;
}
