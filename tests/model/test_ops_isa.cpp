// Every kernel path against a double-precision reference on odd shapes (row tails, columns not a
// multiple of the panel, heads narrower than a vector): the packed linear with its fused
// epilogues, attention and layer norm. ctest runs this file once per path with MOTUS_ISA set
// (ops_isa.generic, ops_isa.avx2, ops_isa.avx512); a path this CPU cannot run is skipped by name.
// Each run also counts which ISA's compiled code the kernels entered (kernel_table.h).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "ops_test_util.h"
#include "runtime/model/cpu_features.h"
#include "runtime/model/generator.h"
#include "runtime/model/kernel_table.h"
#include "runtime/model/model.h"
#include "runtime/model/ops.h"
#include "runtime/model/packed_linear.h"

using namespace motus;
using namespace motus::ops;

namespace {

using Ctx = motus::test::OpsCtx;
using motus::test::randv;

// The path asked for by MOTUS_ISA must be the one that runs; otherwise this CPU lacks it.
void require_requested_isa() {
  const std::string want = requested_isa();
  const std::string got = kernel_isa_name(kernel_isa());
  ::testing::Test::RecordProperty("kernel_isa", got);
  if (!want.empty() && want != got) GTEST_SKIP() << "kernel path " << want << " not available on this CPU (" << cpu_isa_summary() << ")";
}

double gelu_ref(double x) { return 0.5 * x * (1.0 + std::erf(x / std::sqrt(2.0))); }

}  // namespace

TEST(OpsIsa, PackedLinearWithEpiloguesMatchesDoubleReference) {
  require_requested_isa();
  // Two fused parts (q|k style) of 70 and 83 outputs: 153 columns, three panels, the last partial.
  const int M = 61, K = 77, N1 = 70, N2 = 83, N = N1 + N2;
  auto x = randv(static_cast<size_t>(M) * K, 1), w1 = randv(static_cast<size_t>(N1) * K, 2, 0.1f),
       w2 = randv(static_cast<size_t>(N2) * K, 3, 0.1f), b1 = randv(N1, 4), b2 = randv(N2, 5);
  PackedLinear pl({LinearW{w1.data(), b1.data(), N1, K}, LinearW{w2.data(), b2.data(), N2, K}});
  for (int ep = 0; ep < 2; ++ep) {
    const bool gelu = ep == 1;
    // A strided output (one slice of a concatenation) for the plain epilogue; the portable path
    // fuses GELU only into a contiguous one.
    const int ldy = gelu ? N : N + 5;
    const auto res = randv(static_cast<size_t>(M) * ldy, 6);
    std::vector<double> ref(static_cast<size_t>(M) * ldy, 0);
    for (int i = 0; i < M; ++i)
      for (int j = 0; j < N; ++j) {
        const float* w = j < N1 ? w1.data() + static_cast<long>(j) * K : w2.data() + static_cast<long>(j - N1) * K;
        double s = j < N1 ? b1[j] : b2[j - N1];
        for (int k = 0; k < K; ++k) s += double(x[i * K + k]) * w[k];
        s += res[i * ldy + j];
        ref[i * ldy + j] = gelu ? gelu_ref(s) : s;
      }
    std::vector<float> y1(static_cast<size_t>(M) * ldy, 0), y3(y1.size(), 0);
    Ctx c1(1), c3(3);
    const Epilogue e = gelu ? Epilogue::gelu : Epilogue::none;
    linear(c1.ctx, pl, x.data(), M, K, y1.data(), ldy, res.data(), ldy, e);
    linear(c3.ctx, pl, x.data(), M, K, y3.data(), ldy, res.data(), ldy, e);
    double md = 0;
    for (int i = 0; i < M; ++i)
      for (int j = 0; j < N; ++j) md = std::max(md, std::fabs(y1[i * ldy + j] - ref[i * ldy + j]));
    EXPECT_LT(md, 2e-4) << (gelu ? "gelu" : "bias + residual") << " on " << kernel_isa_name(kernel_isa());
    EXPECT_EQ(y1, y3) << "thread count changed the result";
    for (int i = 0; i < M; ++i)  // the padding past N is never written
      for (int j = N; j < ldy; ++j) ASSERT_EQ(y1[i * ldy + j], 0.0f);
  }
}

TEST(OpsIsa, AttentionMatchesDoubleReferenceForEveryHeadWidth) {
  require_requested_isa();
  for (const int dh : {8, 20, 32, 64}) {
    const int B = 2, H = 3, Lq = 13, Lk = 37, C = H * dh, ld = C + 3;
    auto q = randv(static_cast<size_t>(B) * Lq * ld, 10 + dh), k = randv(static_cast<size_t>(B) * Lk * ld, 20 + dh),
         v = randv(static_cast<size_t>(B) * Lk * ld, 30 + dh);
    std::vector<double> ref(static_cast<size_t>(B) * Lq * C);
    for (int b = 0; b < B; ++b)
      for (int h = 0; h < H; ++h)
        for (int i = 0; i < Lq; ++i) {
          std::vector<double> s(Lk);
          double mx = -1e300, sum = 0;
          for (int j = 0; j < Lk; ++j) {
            double d = 0;
            for (int c = 0; c < dh; ++c)
              d += double(q[(b * Lq + i) * ld + h * dh + c]) * k[(b * Lk + j) * ld + h * dh + c];
            s[j] = d / std::sqrt(double(dh));
            mx = std::max(mx, s[j]);
          }
          for (double& e : s) sum += (e = std::exp(e - mx));
          for (int c = 0; c < dh; ++c) {
            double o = 0;
            for (int j = 0; j < Lk; ++j) o += s[j] / sum * v[(b * Lk + j) * ld + h * dh + c];
            ref[(b * Lq + i) * C + h * dh + c] = o;
          }
        }
    std::vector<float> o1(ref.size()), o3(ref.size());
    Ctx c1(1), c3(3);
    attention(c1.ctx, B, H, dh, q.data(), Lq, ld, k.data(), v.data(), Lk, ld, ld, o1.data(), C);
    attention(c3.ctx, B, H, dh, q.data(), Lq, ld, k.data(), v.data(), Lk, ld, ld, o3.data(), C);
    double md = 0;
    for (size_t i = 0; i < ref.size(); ++i) md = std::max(md, std::fabs(o1[i] - ref[i]));
    EXPECT_LT(md, 1e-4) << "dh " << dh << " on " << kernel_isa_name(kernel_isa());
    EXPECT_EQ(o1, o3) << "dh " << dh;
  }
}

TEST(OpsIsa, LayerNormMatchesDoubleReference) {
  require_requested_isa();
  for (const int C : {77, 128, 5}) {
    const int R = 23;
    auto x = randv(static_cast<size_t>(R) * C, 40 + C, 3.0f), g = randv(C, 41), b = randv(C, 42);
    std::vector<double> ref(x.size());
    for (int r = 0; r < R; ++r) {
      double m = 0, v = 0;
      for (int c = 0; c < C; ++c) m += x[r * C + c];
      m /= C;
      for (int c = 0; c < C; ++c) v += (x[r * C + c] - m) * (x[r * C + c] - m);
      const double rs = 1.0 / std::sqrt(v / C + 1e-5);
      for (int c = 0; c < C; ++c) ref[r * C + c] = (x[r * C + c] - m) * rs * g[c] + b[c];
    }
    std::vector<float> y(x.size());
    Ctx c2(2);
    layer_norm(c2.ctx, x.data(), R, C, g.data(), b.data(), 1e-5f, y.data());
    double md = 0;
    for (size_t i = 0; i < ref.size(); ++i) md = std::max(md, std::fabs(y[i] - ref[i]));
    EXPECT_LT(md, 1e-4) << "C " << C << " on " << kernel_isa_name(kernel_isa());
    layer_norm(c2.ctx, x.data(), R, C, g.data(), b.data(), 1e-5f, x.data());  // in place
    EXPECT_EQ(x, y);
  }
}

// Every op and a whole sampled window (guided, with known frames; bf16 too where the CPU has
// it) while the kernels count their entries: a capped run enters only its own ISA's code, so
// MOTUS_ISA=generic executes none of motus' AVX2 or AVX-512 code.
TEST(OpsIsa, EveryKernelCallRunsTheRequestedIsa) {
  require_requested_isa();
  const KernelIsa isa = kernel_isa();
  count_kernels(true);
  {
    const int M = 50, K = 40, N = 70;
    auto x = randv(static_cast<size_t>(M) * K, 1), w = randv(static_cast<size_t>(N) * K, 2, 0.1f), b = randv(N, 3);
    PackedLinear pl({LinearW{w.data(), b.data(), N, K}});
    std::vector<float> y(static_cast<size_t>(M) * N);
    Ctx c(2);
    linear(c.ctx, pl, x.data(), M, K, y.data(), N, nullptr, 0, Epilogue::gelu);
    for (const int dh : {32, 80}) {  // 80: wider than the fused heads, the portable softmax
      const int L = 19, C = 2 * dh;
      auto q = randv(static_cast<size_t>(L) * C, 4 + dh);
      std::vector<float> o(q.size());
      attention(c.ctx, 1, 2, dh, q.data(), L, C, q.data(), q.data(), L, C, C, o.data(), C);
    }
    auto g = randv(K, 5), bb = randv(K, 6);
    layer_norm(c.ctx, x.data(), M, K, g.data(), bb.data(), 1e-5f, x.data());
    gelu(c.ctx, x.data(), static_cast<long>(M) * K, true);
  }
  auto model = Model::load(std::string(MOTUS_SOURCE_DIR) + "/tests/model/data/tiny_random.safetensors");
  ThreadPool pool(2);
  Generator gen(*model, pool, {1, 24});
  const int T = 24, D = gen.rep_dim();
  auto feats = randv(static_cast<size_t>(T) * 109, 7), known = randv(static_cast<size_t>(T) * D, 8);
  std::vector<uint8_t> mask(T, 0);
  mask[0] = mask[1] = 1;
  WindowRequest r;
  r.features = feats.data();
  r.frames = T;
  r.known = known.data();
  r.known_mask = mask.data();
  SamplerSettings s;
  s.steps = 2;
  s.guidance = 2.0f;
  std::vector<WindowRequest> reqs{r};
  gen.generate(reqs, s);
  if (Generator::supports_precision("bf16")) {
    s.precision = Precision::bf16;
    gen.generate(reqs, s);
  }
  count_kernels(false);
  const KernelCounts k = kernel_counts();
  const uint64_t mine = isa == KernelIsa::generic ? k.generic : isa == KernelIsa::avx2 ? k.avx2 : k.avx512;
  EXPECT_GT(mine, 0u) << kernel_isa_name(isa) << " kernels never ran";
  EXPECT_EQ(k.generic + k.avx2 + k.avx512, mine)
      << "under " << kernel_isa_name(isa) << ": generic " << k.generic << ", avx2 " << k.avx2 << ", avx512 " << k.avx512;
}

// MOTUS_ISA caps motus' own kernels. The portable path's matrix products are OpenBLAS's, which
// picks its kernels from cpuid when it loads, under OPENBLAS_CORETYPE: ctest's ops_isa.generic
// sets Nehalem (SSE4.2) beside MOTUS_ISA=generic, so nothing in that run uses AVX.
TEST(OpsIsa, OpenBlasRunsTheCoreTheEnvironmentNames) {
  const char* want = std::getenv("OPENBLAS_CORETYPE");
  if (!want) GTEST_SKIP() << "OPENBLAS_CORETYPE unset: OpenBLAS runs its own pick, " << blas_core_name();
  EXPECT_STRCASEEQ(blas_core_name(), want);
}
