// `motus features --audio F --out X.npy`: speech features of a file (or raw PCM on stdin with
// --audio -), streamed chunk by chunk to a (T, 109) float32 .npy.
#include "checks.h"
#include "cli.h"
#include "runtime/clock.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/features_npy.h"

#include <cstdio>
#include <memory>
#include <optional>

namespace {

struct Params {
  std::string audio;
  std::string out;
  std::string format = "s16le";
  int rate = motus::kAudioRate;
  int channels = 1;
  size_t chunk = 16000;
};

int run(const Params& p) {
  const double t0 = motus::now_seconds();
  motus::cli::check_output_file(p.out, "--out");
  std::unique_ptr<motus::AudioSource> src =
      p.audio == "-" ? motus::open_stdin_pcm(motus::parse_pcm_format(p.format), p.rate, p.channels, p.chunk)
                     : motus::open_audio_file(p.audio, p.chunk);
  std::optional<motus::NpyRowWriter> npy;
  if (!p.out.empty()) npy.emplace(p.out, motus::kFeatureDim);

  motus::FeatureExtractor fx;
  std::vector<float> frames;
  int64_t samples = 0, total_frames = 0;
  auto flush = [&] {
    const size_t k = fx.pop(frames);
    if (npy) npy->write_rows(frames.data(), static_cast<int64_t>(k));
    total_frames += static_cast<int64_t>(k);
    frames.clear();
  };
  motus::AudioChunk chunk;
  while (src->read(chunk)) {
    fx.push(chunk.samples.data(), chunk.samples.size());
    samples += static_cast<int64_t>(chunk.samples.size());
    flush();
  }
  fx.finish();
  flush();
  if (npy) npy->close();
  const double secs = static_cast<double>(samples) / motus::kAudioRate;
  const double wall = motus::now_seconds() - t0;
  std::printf("features: %lld frames x %d dims, %.2f s of audio, %.0fx real time%s%s\n",
              static_cast<long long>(total_frames), motus::kFeatureDim, secs, wall > 0 ? secs / wall : 0.0,
              p.out.empty() ? "" : " -> ", p.out.c_str());
  return motus::cli::kOk;
}

motus::cli::Command features_cmd("features", [](CLI::App& app) {
  auto p = std::make_shared<Params>();
  app.description("Compute speech features (30 fps x 109, see runtime/stream/FEATURES.md) of an audio file");
  app.add_option("--audio", p->audio, "Audio file (WAV/FLAC/OGG/...), or - for raw PCM on stdin")->required();
  app.add_option("--out", p->out, "Output .npy, (T, 109) float32");
  app.add_option("--format", p->format, "stdin PCM format: s16le or f32le")->capture_default_str();
  app.add_option("--rate", p->rate, "stdin sample rate in Hz")->capture_default_str();
  app.add_option("--channels", p->channels, "stdin channel count (interleaved)")->capture_default_str();
  app.add_option("--chunk", p->chunk, "Samples per chunk fed to the streaming extractor")
      ->capture_default_str()
      ->check(CLI::Range(size_t{1}, size_t{16000 * 60}));
  return [p]() { return run(*p); };
});

}  // namespace
