// Every bad input gets one clear error naming the file and the problem (or correct output),
// both from the library and from the `motus features` command line.
#include "runtime/error.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "test_audio_util.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <limits>

using namespace motus;
using namespace motus::test;

namespace {

// The InputError message for opening and decoding `path` fully ("" if it decoded).
std::string load_error(const std::string& path) {
  try {
    load_audio_16k(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void expect_error(const std::string& path, const std::string& problem) {
  const std::string msg = load_error(path);
  EXPECT_NE(msg.find(path), std::string::npos) << "message does not name the file: " << msg;
  EXPECT_NE(msg.find(problem), std::string::npos) << "expected '" << problem << "' in: " << msg;
}

std::string motus_bin() {
  char self[4096];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
  self[n > 0 ? n : 0] = 0;
  return (std::filesystem::path(self).parent_path() / "motus").string();
}

struct CliResult {
  int rc;
  std::string output;
};

CliResult run_cli(const std::string& args) {
  const std::string cmd = motus_bin() + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (p && std::fgets(buf, sizeof buf, p)) out += buf;
  const int status = p ? ::pclose(p) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string wav_prefix(size_t bytes) { return read_bytes(sample_speech()).substr(0, bytes); }

}  // namespace

TEST(AudioBadInput, MissingEmptyDirectoryText) {
  expect_error((temp_dir() / "does-not-exist.wav").string(), "no such file");
  expect_error(write_bytes("empty.wav", ""), "empty file");
  expect_error(temp_dir().string(), "is a directory");
  expect_error(write_bytes("text.wav", "this is not audio, just text\n"), "not a readable audio file");
}

TEST(AudioBadInput, TruncatedHeader) {
  for (size_t cut : {4, 12, 30, 40}) {
    SCOPED_TRACE(cut);
    expect_error(write_bytes("trunc" + std::to_string(cut) + ".wav", wav_prefix(cut)), "not a readable audio file");
  }
  // A complete header cut inside the data's size field opens but holds nothing.
  expect_error(write_bytes("trunc43.wav", wav_prefix(43)), "contains no audio samples");
}

TEST(AudioBadInput, HeaderClaimingMoreDataDecodesWhatIsThere) {
  const size_t bytes = 100000;  // the header still claims the full 18 s
  const auto cut = load_audio_16k(write_bytes("short.wav", wav_prefix(bytes)));
  const auto full = load_audio_16k(sample_speech());
  ASSERT_EQ(cut.size(), (bytes - 44) / 2);
  EXPECT_TRUE(std::equal(cut.begin(), cut.end(), full.begin()));
}

TEST(AudioBadInput, NanAndInfSamples) {
  auto x = sine(200, 16000, 4000);
  x[1234] = std::numeric_limits<float>::quiet_NaN();
  expect_error(write_sound("nan.wav", x, 16000, 1, SF_FORMAT_WAV | SF_FORMAT_FLOAT), "sample 1234 (0.077 s), channel 0 is NaN");
  x[1234] = 0;
  x[3999] = -std::numeric_limits<float>::infinity();
  expect_error(write_sound("inf.wav", x, 16000, 1, SF_FORMAT_WAV | SF_FORMAT_FLOAT), "is infinite");
  // The extractor guards its own input too.
  FeatureExtractor fx;
  const float bad[3] = {0.f, std::numeric_limits<float>::quiet_NaN(), 0.f};
  EXPECT_THROW(fx.push(bad, 3), InputError);
}

TEST(AudioBadInput, NoSamplesAndAbsurdRate) {
  expect_error(write_sound("nodata.wav", {}, 16000, 1, SF_FORMAT_WAV | SF_FORMAT_PCM_16), "no audio samples");
  expect_error(write_sound("rate.wav", sine(10, 200, 200), 200, 1, SF_FORMAT_WAV | SF_FORMAT_PCM_16),
               "unsupported sample rate 200 Hz");
}

TEST(AudioBadInput, CliPrintsOneLineAndExitsNonZero) {
  const std::string cases[] = {write_bytes("cli_empty.wav", ""), temp_dir().string(),
                               write_bytes("cli_text.wav", "hello\n"), write_bytes("cli_trunc.wav", wav_prefix(30))};
  for (const auto& path : cases) {
    SCOPED_TRACE(path);
    const auto r = run_cli("features --audio '" + path + "' --out '" + (temp_dir() / "cli.npy").string() + "'");
    EXPECT_EQ(r.rc, 1) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_NE(r.output.find("error: " + path + ": "), std::string::npos) << r.output;
  }
  const auto ok = run_cli("features --audio '" + sample_speech() + "'");
  EXPECT_EQ(ok.rc, 0) << ok.output;
  EXPECT_NE(ok.output.find("540 frames x 109 dims, 18.00 s of audio"), std::string::npos) << ok.output;
}
