// `motus bench features`: feature extraction speed on one core, as a multiple of real time,
// whole signal vs 10 ms streaming chunks side by side, plus peak memory of a long stream.
#include "cli.h"
#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <cstdio>
#include <memory>

namespace {

struct Params {
  std::string audio = std::string(MOTUS_SOURCE_DIR) + "/assets/samples/beat2_scott_excerpt.wav";
  double min_seconds = 2.0;
  double long_minutes = 60;
};

// Resident memory now (VmRSS), to tell the libraries' share from what extraction adds.
double current_rss_mib() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return 0;
  char line[256];
  double kib = 0;
  while (std::fgets(line, sizeof line, f))
    if (std::sscanf(line, "VmRSS: %lf kB", &kib) == 1) break;
  std::fclose(f);
  return kib / 1024.0;
}

double peak_rss_mib() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;
}

// Runs `fn` until at least min_s of wall time has passed; returns audio seconds per wall second.
template <typename F>
double speed(double audio_s, double min_s, F&& fn) {
  int reps = 0;
  const double t0 = motus::now_seconds();
  double t = t0;
  do {
    fn();
    ++reps;
    t = motus::now_seconds();
  } while (t - t0 < min_s);
  return audio_s * reps / (t - t0);
}

int run(const Params& p) {
  const bool pinned = motus::cli::pin_to_one_core();

  const double rss_start = current_rss_mib();
  const double t_load = motus::now_seconds();
  const std::vector<float> x = motus::load_audio_16k(p.audio);
  if (x.size() < 16000) throw motus::InputError(p.audio, "bench needs at least 1 s of audio");
  const double audio_s = static_cast<double>(x.size()) / motus::kAudioRate;
  const double decode_x = audio_s / std::max(1e-9, motus::now_seconds() - t_load);

  std::vector<float> whole, chunked;
  const double whole_x = speed(audio_s, p.min_seconds, [&] { whole = motus::extract_features(x.data(), x.size()); });
  const double chunk_x = speed(audio_s, p.min_seconds, [&] { chunked = motus::extract_features_chunked(x.data(), x.size(), 160); });
  double diff = whole.size() == chunked.size() ? 0.0 : INFINITY;
  for (size_t i = 0; i < whole.size() && i < chunked.size(); ++i)
    diff = std::max(diff, static_cast<double>(std::fabs(whole[i] - chunked[i])));
  const double rss_short = peak_rss_mib();

  // A long stream in 10 ms chunks (the clip looped) must keep memory flat.
  const int64_t long_n = static_cast<int64_t>(p.long_minutes * 60 * motus::kAudioRate);
  motus::FeatureExtractor fx;
  std::vector<float> out;
  int64_t frames = 0;
  const double t_long = motus::now_seconds();
  for (int64_t i = 0; i < long_n; i += 160) {
    const size_t at = static_cast<size_t>(i % static_cast<int64_t>(x.size() - 160));
    fx.push(x.data() + at, 160);
    frames += static_cast<int64_t>(fx.pop(out));
    out.clear();
  }
  fx.finish();
  frames += static_cast<int64_t>(fx.pop(out));
  const double long_x = p.long_minutes * 60 / std::max(1e-9, motus::now_seconds() - t_long);

  std::printf("bench features: %s (%.1f s), %s\n", p.audio.c_str(), audio_s,
              motus::cli::pin_note(pinned));
  std::printf("  %-34s %9.0fx real time\n", "decode + resample (libsndfile)", decode_x);
  std::printf("  %-34s %9.0fx real time  (baseline)\n", "extract, whole signal", whole_x);
  std::printf("  %-34s %9.0fx real time  (%.2f of baseline)\n", "extract, 10 ms chunks", chunk_x, chunk_x / whole_x);
  std::printf("  %-34s %9.2g\n", "max |whole - chunked|", diff);
  std::printf("  %-34s %9.1f MiB\n", "RSS at start (CLI's libraries)", rss_start);
  std::printf("  %-34s %9.1f MiB (+%.1f)\n", "peak RSS after the clip", rss_short, rss_short - rss_start);
  std::printf("  %-34s %9.0fx real time, %lld frames, peak RSS %.1f MiB (+%.1f)\n",
              (std::to_string(static_cast<int>(p.long_minutes)) + " min stream (clip looped), 10 ms").c_str(), long_x,
              static_cast<long long>(frames), peak_rss_mib(),
              peak_rss_mib() - rss_start);
  return diff <= 1e-5 ? motus::cli::kOk : motus::cli::kRuntime;
}

motus::cli::BenchSubject bench_features("features", [](CLI::App& app) {
  auto p = std::make_shared<Params>();
  app.description("Feature extraction speed (x real time, one core) and peak memory");
  app.add_option("--audio", p->audio, "Speech file to measure on")->capture_default_str();
  app.add_option("--min-seconds", p->min_seconds, "Minimum wall time per measurement")->capture_default_str();
  app.add_option("--long-minutes", p->long_minutes, "Length of the synthetic stream for the memory check")
      ->capture_default_str();
  return [p]() { return run(*p); };
});

}  // namespace
