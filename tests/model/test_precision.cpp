// The bf16 path (AMX / AVX512_BF16 kernels) against the exact fp32 path on the shipped model.
// Skipped, with the reason, on CPUs without AVX512_BF16.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "runtime/model/cpu_features.h"
#include "runtime/model/generator.h"
#include "runtime/model/graph.h"
#include "runtime/model/model.h"
#include "runtime/thread_pool.h"

namespace {

const std::string kShipped = std::string(MOTUS_SOURCE_DIR) + "/assets/models/default.safetensors";

#define SKIP_WITHOUT_BF16()                                                                        \
  if (!motus::Graph::supports(motus::ops::Precision::bf16))                                        \
  GTEST_SKIP() << "this CPU has no AVX512_BF16 (" << motus::ops::cpu_isa_summary()                 \
               << "): the bf16 path is unavailable here and fp32 runs instead"

struct Forward {
  std::unique_ptr<motus::Model> model = motus::Model::load(kShipped);
  motus::Graph graph{*model};
  int B = 2, T = 60;
  std::vector<float> x, a, t, keep;
  std::vector<int> emo, id;
  Forward() {
    const auto& c = model->config();
    std::mt19937 g(9);
    std::normal_distribution<float> nd;
    x.resize(static_cast<size_t>(B) * T * c.rep_dim);
    a.resize(static_cast<size_t>(B) * T * c.audio_dim);
    for (auto& v : x) v = nd(g);
    for (auto& v : a) v = nd(g);
    t = {700.0f, 700.0f};
    keep = {1.0f, 0.0f};
    emo = {1, 1};
    id = {0, 0};
  }
  std::vector<float> run(motus::ops::Precision p, int threads) {
    motus::ThreadPool pool(threads);
    motus::Arena arena(graph.scratch_bytes(B, T));
    std::vector<motus::Arena> scratch(pool.size());
    for (auto& s : scratch) s.reserve(sizeof(float) * graph.worker_scratch_floats(T));
    motus::ops::OpContext ctx{pool, scratch};
    motus::ForwardInputs in;
    in.batch = B, in.frames = T, in.x_t = x.data(), in.t = t.data(), in.audio = a.data();
    in.emotion = emo.data(), in.identity = id.data(), in.keep = keep.data();
    std::vector<float> out(static_cast<size_t>(B) * T * model->config().rep_dim);
    graph.forward(in, out.data(), arena, ctx, p);
    return out;
  }
};

}  // namespace

// Bound: bf16 weights (8-bit mantissa, relative rounding <= 2^-9) through ~12 matrix products
// of the forward, x0 in normalised units (spread > 1). Measured on the shipped models so far:
// 7.3e-3 and 1.1e-2; 3e-2 leaves room for retrained weights while a wrong kernel is off by >> 0.1.
TEST(Bf16, ForwardMatchesFp32WithinTolerance) {
  SKIP_WITHOUT_BF16();
  Forward f;
  f.graph.prepare(motus::ops::Precision::bf16);
  const auto ref = f.run(motus::ops::Precision::fp32, 2);
  const auto low = f.run(motus::ops::Precision::bf16, 2);
  double md = 0, spread = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    ASSERT_TRUE(std::isfinite(low[i]));
    md = std::max(md, static_cast<double>(std::fabs(ref[i] - low[i])));
    spread = std::max(spread, static_cast<double>(std::fabs(ref[i])));
  }
  RecordProperty("max_abs_diff", std::to_string(md));
  EXPECT_LE(md, 3e-2) << "bf16 forward drifted from fp32";
  EXPECT_GT(md, 0.0) << "bf16 gave bitwise the fp32 result: the bf16 kernels did not run";
  EXPECT_GT(spread, 1.0);
}

TEST(Bf16, ThreadCountDoesNotChangeOutput) {
  SKIP_WITHOUT_BF16();
  Forward f;
  f.graph.prepare(motus::ops::Precision::bf16);
  EXPECT_EQ(f.run(motus::ops::Precision::bf16, 1), f.run(motus::ops::Precision::bf16, 3));
}

TEST(Bf16, GeneratorReportsThePrecisionThatRan) {
  SKIP_WITHOUT_BF16();
  auto model = motus::Model::load(kShipped);
  motus::ThreadPool pool(2);
  motus::Generator gen(*model, pool, {1, 40});
  std::vector<float> feats(40 * 109, 0.1f);
  motus::WindowRequest r;
  r.features = feats.data();
  r.frames = 40;
  r.seed = 3;
  const auto a = gen.generate(std::span(&r, 1), {motus::Sampler::Ddim, 4, 3.0f, motus::ops::Precision::bf16});
  EXPECT_EQ(gen.stats().precision, "bf16");
  const auto b = gen.generate(std::span(&r, 1), {motus::Sampler::Ddim, 4, 3.0f, motus::ops::Precision::fp32});
  EXPECT_EQ(gen.stats().precision, "fp32");
  EXPECT_NE(a, b);
  EXPECT_THROW(motus::ops::parse_precision("fp16"), motus::ArgumentError);
}
