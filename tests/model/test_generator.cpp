// The Generator on a tiny random-weight export (tests/model/data/tiny_random.safetensors,
// written by `python -m motus_train.export --random --size tiny --seed 1`).
#include "runtime/model/generator.h"
#include "runtime/model/sampler_limits.h"
#include "runtime/model/sampler_resolve.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/model/sampler.h"
#include "runtime/thread_pool.h"

// Counts every heap allocation made by this test binary (all threads).
static std::atomic<long> g_allocs{0};
void* operator new(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return ::operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace {

const std::string kTiny = std::string(MOTUS_SOURCE_DIR) + "/tests/model/data/tiny_random.safetensors";

struct Windows {
  std::vector<std::vector<float>> feats, known;
  std::vector<std::vector<uint8_t>> mask;
  std::vector<motus::WindowRequest> reqs;
  Windows(int n, int frames, int D, bool with_known) {
    std::mt19937 g(42);
    std::normal_distribution<float> nd;
    feats.resize(n), known.resize(n), mask.resize(n);
    for (int i = 0; i < n; ++i) {
      feats[i].resize(static_cast<size_t>(frames) * 109);
      for (auto& f : feats[i]) f = nd(g);
      known[i].resize(static_cast<size_t>(frames) * D);
      for (auto& f : known[i]) f = nd(g);
      mask[i].assign(frames, 0);
      for (int f = 0; f < frames / 3; ++f) mask[i][f] = 1;
      motus::WindowRequest r;
      r.features = feats[i].data();
      r.frames = frames;
      r.emotion = i % 2;
      r.identity = i % 3;
      r.seed = 100 + i;
      if (with_known) {
        r.known = known[i].data();
        r.known_mask = mask[i].data();
      }
      reqs.push_back(r);
    }
  }
};

}  // namespace

struct SteadyState {
  long allocs;
  std::string precision;
  long forwards;
};

// Three 40-frame windows generated twice into the same buffers; the second call is measured (the
// first may touch lazy state, e.g. the bf16 weights packed on first use).
SteadyState steady_state(const motus::SamplerSettings& s) {
  auto model = motus::Model::load(kTiny);
  motus::ThreadPool pool(2);
  motus::Generator gen(*model, pool, {3, 40});
  Windows w(3, 40, gen.rep_dim(), true);
  std::vector<std::vector<float>> out(3, std::vector<float>(40 * gen.rep_dim()));
  std::vector<float*> ptrs = {out[0].data(), out[1].data(), out[2].data()};
  gen.generate_into(w.reqs, s, ptrs);
  const long before = g_allocs.load();
  gen.generate_into(w.reqs, s, ptrs);
  return {g_allocs.load() - before, gen.stats().precision, static_cast<long>(gen.stats().forwards)};
}

TEST(Generator, SteadyStateDoesNotAllocate) {
  for (motus::Sampler kind : {motus::Sampler::Ddim, motus::Sampler::Ddpm}) {
    const SteadyState r = steady_state({kind, 12, 3.0f});
    EXPECT_EQ(r.allocs, 0) << motus::sampler_name(kind);
    EXPECT_GT(r.forwards, 0) << motus::sampler_name(kind);
  }
}

// The bf16 path packs its weights on first use (the warm-up), then is as allocation-free.
TEST(Generator, SteadyStateDoesNotAllocateBf16) {
  if (!motus::Generator::supports_precision("bf16")) GTEST_SKIP() << "this CPU has no AVX512_BF16";
  const SteadyState r = steady_state({motus::Sampler::Ddim, 8, 3.0f, motus::ops::Precision::bf16});
  EXPECT_EQ(r.allocs, 0);
  EXPECT_EQ(r.precision, "bf16");
}

TEST(Generator, ThreadCountDoesNotChangeOutput) {
  auto model = motus::Model::load(kTiny);
  std::vector<std::vector<std::vector<float>>> results;
  for (int threads : {1, 2, 4}) {
    motus::ThreadPool pool(threads);
    motus::Generator gen(*model, pool);
    Windows w(2, 35, gen.rep_dim(), false);
    results.push_back(gen.generate(w.reqs, {motus::Sampler::Ddim, 6, 2.5f}));
  }
  EXPECT_EQ(results[0], results[1]);
  EXPECT_EQ(results[0], results[2]);
  EXPECT_NE(results[0][0], results[0][1]);
}

TEST(Generator, KnownFramesAreKeptExactly) {
  auto model = motus::Model::load(kTiny);
  motus::ThreadPool pool(2);
  motus::Generator gen(*model, pool);
  const int D = gen.rep_dim(), T = 30;
  Windows w(1, T, D, true);
  auto out = gen.generate(w.reqs, {motus::Sampler::Ddim, 5, 3.0f});
  for (int f = 0; f < T; ++f)
    for (int j = 0; j < D; ++j) {
      if (w.mask[0][f]) {
        EXPECT_EQ(out[0][f * D + j], w.known[0][f * D + j]);
      }
    }
  for (float v : out[0]) EXPECT_TRUE(std::isfinite(v));
}

TEST(Generator, RejectsBadRequests) {
  auto model = motus::Model::load(kTiny);
  motus::ThreadPool pool(1);
  motus::Generator gen(*model, pool);
  Windows w(1, 20, gen.rep_dim(), false);
  EXPECT_THROW(motus::parse_sampler("euler"), motus::InputError);
  EXPECT_THROW(motus::parse_uncond("audio"), motus::InputError);
  EXPECT_THROW(gen.generate(w.reqs, {motus::Sampler::Ddim, 1001, 1.0f}), motus::InputError);
  w.reqs[0].emotion = 99;
  EXPECT_THROW(gen.generate(w.reqs, {motus::Sampler::Ddim, 5, 1.0f}), motus::InputError);
  w.reqs[0].emotion = 0;
  w.reqs[0].frames = 0;
  EXPECT_THROW(gen.generate(w.reqs, {motus::Sampler::Ddim, 5, 1.0f}), motus::InputError);
}

TEST(Generator, UnsetSettingsResolveToTheModelsDefaultsAndTheGeneratorRefusesUnresolvedOnes) {
  auto model = motus::Model::load(kTiny);
  const motus::ModelConfig& c = model->config();
  motus::ThreadPool pool(1);
  motus::Generator gen(*model, pool);
  Windows w(1, 20, gen.rep_dim(), false);
  const motus::SamplerSettings offline = motus::resolve_sampler(&c, false, {});
  EXPECT_EQ(offline.steps, c.offline_steps);
  EXPECT_EQ(offline.guidance, c.guidance);
  const motus::SamplerSettings live = motus::resolve_sampler(&c, true, {});
  EXPECT_EQ(live.steps, c.live_steps);
  EXPECT_EQ(live.guidance, c.default_guidance(true));
  const motus::SamplerSettings bare = motus::resolve_sampler(nullptr, true, {});
  EXPECT_EQ(bare.steps, motus::kFallbackLiveSteps);
  EXPECT_EQ(bare.guidance, motus::kFallbackGuidance);
  motus::SamplerRequest given;
  given.steps = 3;
  given.guidance = 0.5f;
  EXPECT_EQ(motus::resolve_sampler(&c, false, given).steps, 3);
  EXPECT_EQ(motus::resolve_sampler(&c, false, given).guidance, 0.5f);
  given.steps = motus::kMaxSteps + 1;
  try {
    motus::resolve_sampler(&c, false, given);
    FAIL() << "accepted too many steps";
  } catch (const motus::InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("steps: ", 0), 0u) << e.what();  // names the parameter, no CLI flag
  }
  given.steps = 3;
  given.guidance = motus::kMaxGuidance * 2;
  EXPECT_THROW(motus::resolve_sampler(&c, false, given), motus::InputError);
  const auto resolved = gen.generate(w.reqs, offline);
  EXPECT_EQ(resolved, gen.generate(w.reqs, {motus::Sampler::Ddim, c.offline_steps, c.guidance}));
  EXPECT_THROW(gen.generate(w.reqs, {motus::Sampler::Ddim, 0, -1.0f}), motus::InputError);
  // And not some other setting: one step fewer gives other motion.
  ASSERT_GT(c.offline_steps, 1);
  EXPECT_NE(resolved, gen.generate(w.reqs, {motus::Sampler::Ddim, c.offline_steps - 1, c.guidance}));
}

TEST(Model, RefusesBrokenFiles) {
  EXPECT_THROW(motus::Model::load("/nonexistent.safetensors"), motus::InputError);
  try {
    motus::Model::load(std::string(MOTUS_SOURCE_DIR) + "/tests/model/test_generator.cpp");
    FAIL();
  } catch (const motus::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("test_generator.cpp"), std::string::npos);
  }
}

// Windows generated together equal the same windows generated one at a time, bit for bit, with
// either unconditional pass (with the speech dropped, the batch shares one audio branch run for
// its unconditional half: graph.cpp).
TEST(Generator, BatchedWindowsEqualOneAtATime) {
  auto model = motus::Model::load(kTiny);
  motus::ThreadPool pool(2);
  for (motus::Uncond u : {motus::Uncond::Speech, motus::Uncond::Style}) {
    SCOPED_TRACE(motus::uncond_name(u));
    motus::SamplerSettings s{motus::Sampler::Ddim, 5, 2.5f};
    s.uncond = u;
    motus::Generator gen(*model, pool);
    Windows w(4, 40, gen.rep_dim(), false);
    const auto together = gen.generate(w.reqs, s);
    for (int i = 0; i < 4; ++i) {
      const auto alone = gen.generate(std::span<const motus::WindowRequest>(&w.reqs[i], 1), s);
      EXPECT_EQ(alone[0], together[i]) << "window " << i;
    }
  }
}

// The sampler's loop contract (sampler.h): timesteps largest first, noise only where DDPM
// integrates it, the last step returns x0 itself, and the clamp touches only masked elements.
TEST(DiffusionSampler, OwnsTheTimestepsAndTheStepArithmetic) {
  motus::DiffusionSampler ddim(motus::Schedule::cosine(1000, 0.008));
  ddim.set_timesteps(motus::Sampler::Ddim, 8);
  ASSERT_EQ(ddim.count(), 8);
  EXPECT_EQ(ddim.timestep(0), 999);
  EXPECT_EQ(ddim.timestep(7), 0);
  for (int k = 1; k < ddim.count(); ++k) {
    EXPECT_LT(ddim.timestep(k), ddim.timestep(k - 1));
    EXPECT_GT(ddim.alpha_bar(k), ddim.alpha_bar(k - 1));
    EXPECT_FALSE(ddim.draws_noise(k));
  }
  motus::DiffusionSampler ddpm(motus::Schedule::cosine(1000, 0.008));
  ddpm.set_timesteps(motus::Sampler::Ddpm, 5);
  EXPECT_TRUE(ddpm.draws_noise(0));
  EXPECT_FALSE(ddpm.draws_noise(4));
  EXPECT_THROW(ddpm.set_timesteps(motus::Sampler::Ddpm, 1001), motus::InputError);

  const long n = 6;
  std::vector<float> x = {1, 2, 3, 4, 5, 6}, x0 = {0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.5f}, z(n, 0.25f);
  std::vector<float> mask = {1, 0, 1, 0, 0, 0}, known(n, 2.0f), eps(n, 1.0f);
  std::vector<float> y = x;
  ddim.add_noise(3, known.data(), eps.data(), mask.data(), y.data(), n);
  const double ab = ddim.alpha_bar(3);
  EXPECT_FLOAT_EQ(y[0], static_cast<float>(std::sqrt(ab)) * 2.0f + static_cast<float>(std::sqrt(1 - ab)));
  EXPECT_EQ(y[1], x[1]);
  EXPECT_EQ(y[5], x[5]);
  y = x;
  ddim.step(2, x0.data(), nullptr, y.data(), n);  // DDIM moves x towards x0
  for (long i = 0; i < n; ++i) EXPECT_LT(std::fabs(y[i] - x0[i]), std::fabs(x[i] - x0[i]));
  y = x;
  ddim.step(7, x0.data(), nullptr, y.data(), n);
  EXPECT_EQ(y, x0);
  std::vector<float> a = x, b = x;
  ddpm.step(1, x0.data(), z.data(), a.data(), n);
  std::vector<float> z2(n, -0.25f);
  ddpm.step(1, x0.data(), z2.data(), b.data(), n);
  EXPECT_NE(a, b) << "DDPM integrates its noise";
}
