// Helpers for the audio tests: real files written with libsndfile into a per-test temp dir.
#pragma once
#include <sndfile.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace motus::test {

inline std::filesystem::path temp_dir() {
  const auto d = std::filesystem::temp_directory_path() / ("motus_audio_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

// Interleaved frames -> file in `format` (SF_FORMAT_WAV | SF_FORMAT_PCM_16, ...).
inline std::string write_sound(const std::string& name, const std::vector<float>& interleaved, int rate, int channels,
                               int format) {
  const std::string path = (temp_dir() / name).string();
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = channels;
  info.format = format;
  SNDFILE* sf = sf_open(path.c_str(), SFM_WRITE, &info);
  if (!sf) throw std::runtime_error("test: cannot write " + path + ": " + sf_strerror(nullptr));
  // Float data must reach float files untouched (no clipping/normalisation).
  sf_command(sf, SFC_SET_NORM_FLOAT, nullptr, SF_TRUE);
  sf_writef_float(sf, interleaved.data(), static_cast<sf_count_t>(interleaved.size() / channels));
  sf_close(sf);
  return path;
}

inline std::vector<float> sine(double freq, double rate, size_t n, double amp = 0.5, int channels = 1) {
  std::vector<float> x(n * channels);
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < channels; ++c) x[i * channels + c] = static_cast<float>(amp * std::sin(2 * M_PI * freq * i / rate));
  return x;
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

inline std::string write_bytes(const std::string& name, const std::string& bytes) {
  const std::string path = (temp_dir() / name).string();
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// Frequency of a clean tone from its upward zero crossings.
inline double tone_frequency(const std::vector<float>& x, double rate) {
  int first = -1, last = -1, count = 0;
  for (size_t i = 1; i < x.size(); ++i)
    if (x[i - 1] < 0 && x[i] >= 0) {
      if (first < 0) first = static_cast<int>(i);
      last = static_cast<int>(i);
      ++count;
    }
  return count > 1 ? (count - 1) * rate / (last - first) : 0;
}

inline double rms(const std::vector<float>& x, size_t from = 0, size_t to = SIZE_MAX) {
  to = std::min(to, x.size());
  double s = 0;
  for (size_t i = from; i < to; ++i) s += static_cast<double>(x[i]) * x[i];
  return to > from ? std::sqrt(s / (to - from)) : 0;
}

inline std::string sample_speech() { return std::string(MOTUS_SOURCE_DIR) + "/assets/samples/beat2_scott_excerpt.wav"; }

}  // namespace motus::test
