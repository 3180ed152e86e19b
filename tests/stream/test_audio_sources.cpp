// Real decoding through libsndfile, libsamplerate, pipes and PortAudio (no mocks).
#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/ring_buffer.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/resample.h"
#include "test_audio_util.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <thread>

using namespace motus;
using namespace motus::test;

namespace {

std::vector<float> read_all(AudioSource& src, std::vector<AudioChunk>* chunks = nullptr) {
  std::vector<float> all;
  AudioChunk c;
  while (src.read(c)) {
    EXPECT_EQ(c.first_sample, static_cast<int64_t>(all.size()));
    all.insert(all.end(), c.samples.begin(), c.samples.end());
    if (chunks) chunks->push_back(c);
  }
  return all;
}

struct FormatCase {
  const char* name;
  int format;
  double tolerance;  // on the 16 kHz tone's RMS relative error
};

}  // namespace

TEST(AudioFile, EveryFormatAnyRateAndChannelsBecomes16kMono) {
  const FormatCase cases[] = {
      {"u8.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_U8, 0.05},   {"s16.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16, 0.01},
      {"s24.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_24, 0.01},  {"s32.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_32, 0.01},
      {"f32.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 0.01},   {"f64.wav", SF_FORMAT_WAV | SF_FORMAT_DOUBLE, 0.01},
      {"x.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 0.01},  {"x.ogg", SF_FORMAT_OGG | SF_FORMAT_VORBIS, 0.05},
  };
  const int rate = 44100, channels = 2;
  const size_t n = rate;  // 1 s
  const auto tone = sine(440, rate, n, 0.5, channels);
  for (const auto& fc : cases) {
    SCOPED_TRACE(fc.name);
    const std::string path = write_sound(fc.name, tone, rate, channels, fc.format);
    auto src = open_audio_file(path, 1000);
    EXPECT_EQ(src->name(), path);
    const auto x = read_all(*src);
    EXPECT_NEAR(static_cast<double>(x.size()), 16000.0, 16.0);
    EXPECT_NEAR(tone_frequency(x, 16000), 440.0, 2.0);
    EXPECT_NEAR(rms(x, 2000, 14000), 0.5 / std::sqrt(2.0), 0.5 / std::sqrt(2.0) * fc.tolerance);
  }
}

TEST(AudioFile, Pcm16At16kPassesThroughBitExact) {
  std::vector<float> x(3000);
  for (size_t i = 0; i < x.size(); ++i) x[i] = static_cast<float>((static_cast<int>(i * 37) % 2001) - 1000) / 32768.0f;
  const std::string path = write_sound("exact.wav", x, 16000, 1, SF_FORMAT_WAV | SF_FORMAT_PCM_16);
  const auto y = load_audio_16k(path);
  ASSERT_EQ(y.size(), x.size());
  for (size_t i = 0; i < x.size(); ++i) ASSERT_EQ(y[i], x[i]) << i;
}

TEST(AudioFile, DownmixIsTheMeanOfChannels) {
  const size_t n = 1600;
  std::vector<float> st(n * 2);
  for (size_t i = 0; i < n; ++i) {
    st[2 * i] = 0.5f;
    st[2 * i + 1] = -0.25f;
  }
  const auto y = load_audio_16k(write_sound("dc.wav", st, 16000, 2, SF_FORMAT_WAV | SF_FORMAT_FLOAT));
  ASSERT_EQ(y.size(), n);
  for (float v : y) ASSERT_FLOAT_EQ(v, 0.125f);
}

TEST(AudioFile, ChunksAreContiguousAndTimestamped) {
  const std::string path = write_sound("chunks.wav", sine(300, 16000, 16000 + 77), 16000, 1,
                                       SF_FORMAT_WAV | SF_FORMAT_PCM_16);
  const double before = now_seconds();
  auto src = open_audio_file(path, 160);
  std::vector<AudioChunk> chunks;
  const auto x = read_all(*src, &chunks);
  ASSERT_EQ(x.size(), 16077u);
  ASSERT_EQ(chunks.size(), 101u);
  for (size_t i = 0; i + 1 < chunks.size(); ++i) EXPECT_EQ(chunks[i].samples.size(), 160u);
  EXPECT_EQ(chunks.back().samples.size(), 77u);
  const double origin = chunks[0].capture_time;
  EXPECT_GE(origin, before);
  for (const auto& c : chunks) EXPECT_NEAR(c.capture_time - origin, c.first_sample / 16000.0, 1e-9);
}

TEST(AudioFile, MemoryDecodeEqualsFileDecode) {
  const std::string path = sample_speech();
  const std::string bytes = read_bytes(path);
  auto mem = open_audio_memory(bytes.data(), bytes.size(), "speech-in-memory");
  EXPECT_EQ(mem->name(), "speech-in-memory");
  const auto a = read_all(*mem);
  const auto b = load_audio_16k(path);
  EXPECT_EQ(a, b);
  EXPECT_GT(b.size(), 15u * 16000);
}

TEST(AudioPcm, PipedS16At16kAndF32StereoAt48k) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  std::vector<int16_t> s16(8000);
  for (size_t i = 0; i < s16.size(); ++i) s16[i] = static_cast<int16_t>(10000 * std::sin(2 * M_PI * 250 * i / 16000.0));
  // Odd-sized writes split samples across reads, as a real pipe does.
  std::thread writer([&] {
    const char* p = reinterpret_cast<const char*>(s16.data());
    size_t left = s16.size() * 2;
    while (left) {
      const size_t k = std::min<size_t>(left, 333);
      EXPECT_EQ(::write(fds[1], p, k), static_cast<ssize_t>(k));
      p += k;
      left -= k;
    }
    ::close(fds[1]);
  });
  auto src = open_pcm_fd(fds[0], "stdin", PcmFormat::S16LE, 16000);
  const auto x = read_all(*src);
  writer.join();
  ::close(fds[0]);
  ASSERT_EQ(x.size(), s16.size());
  for (size_t i = 0; i < x.size(); ++i) ASSERT_EQ(x[i], s16[i] / 32768.0f);

  ASSERT_EQ(::pipe(fds), 0);
  const auto st = sine(1000, 48000, 48000, 0.5, 2);
  std::thread writer2([&] {
    EXPECT_EQ(::write(fds[1], st.data(), st.size() * 4), static_cast<ssize_t>(st.size() * 4));
    ::close(fds[1]);
  });
  auto src2 = open_pcm_fd(fds[0], "stdin", parse_pcm_format("f32le"), 48000, 2);
  const auto y = read_all(*src2);
  writer2.join();
  ::close(fds[0]);
  EXPECT_NEAR(static_cast<double>(y.size()), 16000.0, 8.0);
  EXPECT_NEAR(tone_frequency(y, 16000), 1000.0, 2.0);
}

TEST(AudioPcm, RejectsUnknownFormatAndRates) {
  EXPECT_THROW(parse_pcm_format("mp3"), InputError);
  EXPECT_THROW(open_pcm_fd(0, "stdin", PcmFormat::S16LE, 10), InputError);
  EXPECT_THROW(open_pcm_fd(0, "stdin", PcmFormat::S16LE, 16000, 0), InputError);
}

TEST(Resampler, KeepsThePassbandAndRemovesAliases) {
  Resampler rs(48000, 16000);
  EXPECT_FALSE(rs.passthrough());
  const auto keep = sine(7000, 48000, 48000);
  std::vector<float> out;
  for (size_t i = 0; i < keep.size(); i += 4800) rs.process(keep.data() + i, 4800, out, i + 4800 >= keep.size());
  EXPECT_NEAR(static_cast<double>(out.size()), 16000.0, 4.0);
  EXPECT_NEAR(rms(out, 1000, 15000), 0.5 / std::sqrt(2.0), 0.02);
  Resampler rs2(48000, 16000);
  const auto alias = sine(12000, 48000, 48000);  // above 8 kHz: must not fold back to 4 kHz
  std::vector<float> out2;
  rs2.process(alias.data(), alias.size(), out2, true);
  EXPECT_LT(rms(out2, 1000, 15000), 0.01);
}

TEST(Paced, ReleasesNoChunkBeforeItsAudioWouldExist) {
  const std::string path = write_sound("paced.wav", sine(200, 16000, 4800), 16000, 1, SF_FORMAT_WAV | SF_FORMAT_PCM_16);
  const double speed = 8.0;
  auto src = make_paced(open_audio_file(path, 800), speed);
  AudioChunk c;
  double start = -1;
  int n = 0;
  while (src->read(c)) {
    const double now = now_seconds();
    if (start < 0) start = c.capture_time;
    EXPECT_NEAR(c.capture_time - start, c.first_sample / 16000.0 / speed, 1e-9);
    EXPECT_GE(now, c.capture_time + c.samples.size() / 16000.0 / speed - 1e-6);
    ++n;
  }
  EXPECT_EQ(n, 6);
}

TEST(Microphone, NoDeviceGivesAClearErrorOrAListedDeviceOpens) {
  const auto devs = list_input_devices();
  if (devs.empty()) {
    try {
      open_microphone("");
      FAIL() << "open_microphone succeeded with no input device";
    } catch (const RuntimeError& e) {
      EXPECT_NE(std::string(e.what()).find("no audio input device"), std::string::npos) << e.what();
    }
  } else {
    EXPECT_THROW(open_microphone("no-such-device-name-xyz"), InputError);
    EXPECT_THROW(open_microphone("99999"), InputError);
  }
}

TEST(SpscRing, TransfersInOrderAcrossThreadsAndCountsDrops) {
  SpscRing<int> ring(1024);
  EXPECT_EQ(ring.capacity(), 1024u);
  const int total = 200000;
  std::thread producer([&] {
    int next = 0;
    while (next < total) {
      int block[64];
      const int k = std::min(64, total - next);
      for (int i = 0; i < k; ++i) block[i] = next + i;
      const size_t pushed = ring.try_push(block, k);  // partial pushes are retried below
      next += static_cast<int>(pushed);
      if (pushed == 0) std::this_thread::yield();
    }
  });
  int expect = 0;
  int buf[100];
  while (expect < total) {
    const size_t k = ring.try_pop(buf, 100);
    for (size_t i = 0; i < k; ++i) ASSERT_EQ(buf[i], expect++);
    if (k == 0) std::this_thread::yield();
  }
  producer.join();
  // The producer only pushed what fit, so the drop counter counts the refused remainder.
  SpscRing<int> small(4);
  int five[5] = {1, 2, 3, 4, 5};
  EXPECT_EQ(small.try_push(five, 5), 4u);
  EXPECT_EQ(small.dropped(), 1u);
  EXPECT_EQ(small.size(), 4u);
}
