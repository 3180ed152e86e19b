// Six hours of audio through the command line, piped as raw PCM: the output must be complete
// and memory must stay bounded (the whole input would be 1.4 GB as floats).
#include "runtime/stream/features.h"
#include "test_audio_util.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>

#include <cstring>
#include <fstream>

using namespace motus;
using namespace motus::test;

namespace {
std::string motus_bin() {
  char self[4096];
  const ssize_t len = ::readlink("/proc/self/exe", self, sizeof self - 1);
  self[len > 0 ? len : 0] = 0;
  return (std::filesystem::path(self).parent_path() / "motus").string();
}

// Peak RSS (KiB) of `motus version`: what the CLI's shared libraries alone take.
long baseline_rss_kib(const std::string& bin) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    ::dup2(devnull, 1);
    ::execl(bin.c_str(), bin.c_str(), "version", static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  int status = 0;
  rusage ru{};
  ::wait4(pid, &status, 0, &ru);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? ru.ru_maxrss : -1;
}
}  // namespace

TEST(FeaturesSlow, SixHoursOnStdinWithBoundedMemory) {
  const std::string bin = motus_bin();
  const long base_kib = baseline_rss_kib(bin);
  ASSERT_GT(base_kib, 0) << bin << " version failed";
  const std::string out = (temp_dir() / "six_hours.npy").string();
  const int64_t n = int64_t{6} * 3600 * kAudioRate;

  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(fds[0], 0);
    ::close(fds[0]);
    ::close(fds[1]);
    ::execl(bin.c_str(), bin.c_str(), "features", "--audio", "-", "--format", "s16le", "--rate", "16000", "--out",
            out.c_str(), static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  ::close(fds[0]);
  // Speech-like test signal: a gliding tone with pauses, written in 1 s blocks.
  std::vector<int16_t> block(kAudioRate);
  for (int64_t s = 0; s < n; s += kAudioRate) {
    for (int i = 0; i < kAudioRate; ++i) {
      const double t = static_cast<double>(s + i) / kAudioRate;
      const bool pause = (s / kAudioRate) % 7 == 6;
      block[i] = pause ? 0 : static_cast<int16_t>(8000 * std::sin(2 * M_PI * (110 + 30 * std::sin(0.5 * t)) * t));
    }
    const char* p = reinterpret_cast<const char*>(block.data());
    size_t left = block.size() * 2;
    while (left) {
      const ssize_t w = ::write(fds[1], p, left);
      ASSERT_GT(w, 0) << std::strerror(errno);
      p += w;
      left -= static_cast<size_t>(w);
    }
  }
  ::close(fds[1]);
  int status = 0;
  rusage ru{};
  ASSERT_EQ(::wait4(pid, &status, 0, &ru), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  // What six hours add to the CLI's own footprint: far below the 1.4 GB the samples would take.
  EXPECT_LT(ru.ru_maxrss - base_kib, 64 * 1024) << "peak RSS " << ru.ru_maxrss << " KiB, baseline " << base_kib;
  const int64_t frames = frame_count(n);
  EXPECT_EQ(static_cast<int64_t>(std::filesystem::file_size(out)), 128 + frames * kFeatureDim * 4);
  std::string header(128, '\0');
  std::ifstream(out, std::ios::binary).read(header.data(), 128);
  EXPECT_NE(header.find("'shape': (" + std::to_string(frames) + ", 109)"), std::string::npos) << header;
  std::filesystem::remove(out);
}
