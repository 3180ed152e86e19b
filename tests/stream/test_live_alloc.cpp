// The live tick allocates nothing once warmed up: a real live stream on the real engine (the
// tiny random-weight model), fed in real time, with every heap allocation of this process
// counted (malloc and its kin, which operator new calls too) from the 60th published pose to
// the last. It covers every path a tick takes: windows landing, misses held and blended back
// (every fifth window made late without allocating), the silence gate, the output low-pass run
// ahead, the lip sync and face, and a full pose queue dropping its oldest. The first
// allocations counted print their stacks, so a failure shows where it came from.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "runtime/clock.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/audio_source.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "stream_test_util.h"
#include "tests/support/wrapped_model.h"

// glibc only, and not under a sanitizer (which owns malloc itself).
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define MOTUS_SANITIZED 1
#endif
#endif
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__) && !defined(MOTUS_SANITIZED)
#define MOTUS_COUNT_MALLOC 1
#include <execinfo.h>
#include <unistd.h>
#endif

namespace {
std::atomic<bool> g_armed{false};
std::atomic<long> g_allocs{0};
thread_local bool t_in_hook = false;
// The stacks of the first few allocations counted (backtrace() itself does not allocate once
// the unwinder is loaded).
constexpr int kStacks = 4, kDepth = 32;
void* g_stacks[kStacks][kDepth];
int g_depths[kStacks];

void counted() {
  if (!g_armed.load(std::memory_order_relaxed) || t_in_hook) return;
  const long i = g_allocs.fetch_add(1, std::memory_order_relaxed);
#ifdef MOTUS_COUNT_MALLOC
  if (i < kStacks) {
    t_in_hook = true;
    g_depths[i] = backtrace(g_stacks[i], kDepth);
    t_in_hook = false;
  }
#else
  (void)i;
#endif
}
}  // namespace

#ifdef MOTUS_COUNT_MALLOC
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void* malloc(size_t n) {
  counted();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t m) {
  counted();
  return __libc_calloc(n, m);
}
void* realloc(void* p, size_t n) {
  counted();
  return __libc_realloc(p, n);
}
void* memalign(size_t a, size_t n) {
  counted();
  return __libc_memalign(a, n);
}
void* aligned_alloc(size_t a, size_t n) {
  counted();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, size_t a, size_t n) {
  counted();
  *out = __libc_memalign(a, n);
  return *out ? 0 : 12;  // ENOMEM
}
}
#endif

using namespace motus;
using namespace motus::test;

namespace {

// The real engine; every fifth window first sleeps 0.7 s, past tiny_live_options()'s fixed
// 0.6 s playout delay, so the tick rides the miss path on any machine. Sleeping allocates
// nothing, and the window goes through the engine's own generate_into.
class LateEveryFifth : public WrappedModel {
 public:
  using WrappedModel::WrappedModel;
  std::vector<std::vector<float>> generate(std::span<const WindowRequest> r, const SamplerSettings& s) override {
    return inner_->generate(r, s);
  }
  void generate_into(std::span<const WindowRequest> r, const SamplerSettings& s, std::span<float* const> out) override {
    if (++calls_ % 5 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(700));
    inner_->generate_into(r, s, out);
  }

 private:
  int calls_ = 0;
};

// Arms the count at the 60th pose and reads it at each later one; keeps what it sees in
// storage reserved up front.
struct CountingSink : PoseSink {
  static constexpr int64_t kWarmUp = 60;
  long at_warm = 0, at_last = 0;
  int64_t poses = 0, model = 0, held = 0, blended = 0, idle = 0, mouth_open = 0;
  bool ended = false;
  void on_pose(const TimedPose& p) override {
    if (p.frame == kWarmUp) {
      at_warm = g_allocs.load();
      g_armed = true;
    }
    if (p.frame >= kWarmUp) {
      at_last = g_allocs.load();
      model += p.source == PoseSource::kModel;
      held += p.source == PoseSource::kHold;
      blended += p.source == PoseSource::kBlendIn;
      idle += p.source == PoseSource::kIdle;
      mouth_open += p.face.mouth_open() > 0.05f;
    }
    ++poses;
  }
  void on_end() override {
    g_armed = false;
    ended = true;
  }
};

}  // namespace

TEST(LiveAlloc, ATickAllocatesNothingAfterWarmUp) {
#ifndef MOTUS_COUNT_MALLOC
  GTEST_SKIP() << "allocations are counted through glibc's malloc, without a sanitizer";
#else
  void* preload[4];
  backtrace(preload, 4);  // loads the unwinder now, not inside a counted allocation

  PipelineOptions o = tiny_live_options();
  o.smooth_hz = 4.0;   // the low-pass run ahead over the lookahead
  o.pose_queue = 16;   // nobody polls: the queue fills and drops its oldest
  Pipeline p(std::make_unique<LateEveryFifth>(make_generator_model(tiny_model(), 1, 1, 24)), o);
  CountingSink sink;
  p.add_sink(&sink);

  // 6 s of speech, then 2.5 s of silence: the gate fades to the idle motion.
  std::vector<float> audio = load_audio_16k(sample_speech());
  audio.resize(static_cast<size_t>(6 * kAudioRate));
  audio.resize(audio.size() + static_cast<size_t>(2.5 * kAudioRate), 0.0f);
  p.start();
  feed_realtime(p, audio);
  g_armed = false;

  ASSERT_TRUE(sink.ended);
  ASSERT_EQ(sink.poses, frame_count(static_cast<int64_t>(audio.size())));
  // Every path was taken after the warm-up, so the count covers them all.
  EXPECT_GT(sink.model, 0);
  EXPECT_GT(sink.held, 0);
  EXPECT_GT(sink.blended, 0);
  EXPECT_GT(sink.idle, 0);
  EXPECT_GT(sink.mouth_open, 0);
  EXPECT_GT(p.stats().poses_dropped, 0);
  const long allocs = sink.at_last - sink.at_warm;
  EXPECT_EQ(allocs, 0) << "heap allocations during " << sink.poses - CountingSink::kWarmUp << " live frames";
  for (long i = 0; i < std::min<long>(allocs, kStacks); ++i) {
    std::fprintf(stderr, "allocation %ld:\n", i + 1);
    backtrace_symbols_fd(g_stacks[i], g_depths[i], STDERR_FILENO);
  }
#endif
}
