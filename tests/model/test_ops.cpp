// Every kernel against a plain double-precision reference, with 1 and 3 threads (which must
// agree bitwise: tiles, not threads, decide the arithmetic).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "runtime/model/ops.h"
#include "ops_test_util.h"

using namespace motus;
using namespace motus::ops;

namespace {

using Ctx = motus::test::OpsCtx;
using motus::test::randv;

float max_diff(const std::vector<float>& a, const std::vector<double>& b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return static_cast<float>(m);
}

}  // namespace

TEST(Ops, LinearMatchesReferenceAndIsThreadIndependent) {
  const int M = 37, K = 70, N = 150, ldy = 160;
  auto x = randv(M * K, 1), w = randv(N * K, 2, 0.1f), b = randv(N, 3);
  std::vector<double> ref(M * ldy, 0);
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < N; ++j) {
      double s = b[j];
      for (int k = 0; k < K; ++k) s += double(x[i * K + k]) * w[j * K + k];
      ref[i * ldy + j] = s;
    }
  std::vector<float> y1(M * ldy, 0), y3(M * ldy, 0);
  Ctx c1(1), c3(3);
  linear(c1.ctx, x.data(), M, K, K, w.data(), b.data(), N, y1.data(), ldy);
  linear(c3.ctx, x.data(), M, K, K, w.data(), b.data(), N, y3.data(), ldy);
  EXPECT_LT(max_diff(y1, ref), 1e-4f);
  EXPECT_EQ(y1, y3);
  // accumulate adds onto y
  linear(c3.ctx, x.data(), M, K, K, w.data(), nullptr, N, y3.data(), ldy, true);
  for (int j = 0; j < N; ++j) EXPECT_NEAR(y3[5 * ldy + j], 2 * ref[5 * ldy + j] - b[j], 1e-3);
}

TEST(Ops, LayerNorm) {
  const int R = 41, C = 96;
  auto x = randv(R * C, 4, 3.0f), g = randv(C, 5), b = randv(C, 6);
  for (auto& v : x) v += 2.0f;  // a non-zero mean
  std::vector<double> ref(R * C);
  for (int r = 0; r < R; ++r) {
    double m = 0, v = 0;
    for (int c = 0; c < C; ++c) m += x[r * C + c];
    m /= C;
    for (int c = 0; c < C; ++c) v += (x[r * C + c] - m) * (x[r * C + c] - m);
    v /= C;
    for (int c = 0; c < C; ++c) ref[r * C + c] = (x[r * C + c] - m) / std::sqrt(v + 1e-5) * g[c] + b[c];
  }
  Ctx c2(2);
  std::vector<float> y(R * C);
  layer_norm(c2.ctx, x.data(), R, C, g.data(), b.data(), 1e-5f, y.data());
  EXPECT_LT(max_diff(y, ref), 2e-5f);
  layer_norm(c2.ctx, x.data(), R, C, g.data(), b.data(), 1e-5f, x.data());  // aliasing
  EXPECT_EQ(x, y);
}

TEST(Ops, GeluExactAndTanh) {
  const long n = 10000;
  std::vector<float> x(n);
  for (long i = 0; i < n; ++i) x[i] = -10.0f + 20.0f * i / (n - 1);
  std::vector<double> ref(n), reft(n);
  for (long i = 0; i < n; ++i) {
    ref[i] = 0.5 * x[i] * (1 + std::erf(x[i] / std::sqrt(2.0)));
    reft[i] = 0.5 * x[i] * (1 + std::tanh(std::sqrt(2 / M_PI) * (x[i] + 0.044715 * std::pow(x[i], 3))));
  }
  Ctx c2(2);
  auto y = x, yt = x;
  gelu(c2.ctx, y.data(), n);
  gelu(c2.ctx, yt.data(), n, true);
  EXPECT_LT(max_diff(y, ref), 2e-6f);
  EXPECT_LT(max_diff(yt, reft), 2e-6f);
}

TEST(Ops, AttentionSelfAndCross) {
  const int B = 2, H = 3, dh = 8, C = H * dh, Lq = 11, Lk = 17, ld = C + 5;
  auto q = randv(B * Lq * ld, 7), k = randv(B * Lk * ld, 8), v = randv(B * Lk * ld, 9);
  std::vector<double> ref(B * Lq * C);
  for (int b = 0; b < B; ++b)
    for (int h = 0; h < H; ++h)
      for (int i = 0; i < Lq; ++i) {
        std::vector<double> s(Lk);
        double m = -1e30, sum = 0;
        for (int j = 0; j < Lk; ++j) {
          double d = 0;
          for (int c = 0; c < dh; ++c) d += double(q[(b * Lq + i) * ld + h * dh + c]) * k[(b * Lk + j) * ld + h * dh + c];
          s[j] = d / std::sqrt(double(dh));
          m = std::max(m, s[j]);
        }
        for (auto& e : s) sum += (e = std::exp(e - m));
        for (int c = 0; c < dh; ++c) {
          double o = 0;
          for (int j = 0; j < Lk; ++j) o += s[j] / sum * v[(b * Lk + j) * ld + h * dh + c];
          ref[(b * Lq + i) * C + h * dh + c] = o;
        }
      }
  Ctx c1(1), c3(3);
  std::vector<float> o1(B * Lq * C), o3(B * Lq * C);
  attention(c1.ctx, B, H, dh, q.data(), Lq, ld, k.data(), v.data(), Lk, ld, ld, o1.data(), C);
  attention(c3.ctx, B, H, dh, q.data(), Lq, ld, k.data(), v.data(), Lk, ld, ld, o3.data(), C);
  EXPECT_LT(max_diff(o1, ref), 1e-5f);
  EXPECT_EQ(o1, o3);
}

TEST(Ops, RotaryInterleavedPairs) {
  const int B = 2, L = 9, C = 12;
  auto x = randv(B * L * C, 10);
  RotaryTable table(16, C, 10000.0f);
  std::vector<double> ref(x.size());
  for (int b = 0; b < B; ++b)
    for (int p = 0; p < L; ++p)
      for (int i = 0; i < C / 2; ++i) {
        double th = p * std::pow(10000.0, -2.0 * i / C);
        double a = x[(b * L + p) * C + 2 * i], c = x[(b * L + p) * C + 2 * i + 1];
        ref[(b * L + p) * C + 2 * i] = a * std::cos(th) - c * std::sin(th);
        ref[(b * L + p) * C + 2 * i + 1] = a * std::sin(th) + c * std::cos(th);
      }
  Ctx c2(2);
  rotary(c2.ctx, table, x.data(), B, L, C);
  EXPECT_LT(max_diff(x, ref), 1e-5f);
  EXPECT_THROW(rotary(c2.ctx, table, x.data(), 1, 17, C), RuntimeError);
}

TEST(Ops, ConvAlongTimeReplicatesTheEdges) {
  const int T = 9, C = 13, k = 5, h = k / 2;
  auto x = randv(static_cast<size_t>(T) * C, 50), w = randv(static_cast<size_t>(C) * k, 51), b = randv(C, 52);
  std::vector<double> ref(x.size());
  for (int f = 0; f < T; ++f)
    for (int c = 0; c < C; ++c) {
      double s = b[c];
      for (int q = 0; q < k; ++q) s += double(w[c * k + q]) * x[std::min(std::max(f + q - h, 0), T - 1) * C + c];
      ref[f * C + c] = s;
    }
  std::vector<float> y(x.size());
  Arena arena;
  arena.reserve(1 << 16);
  conv_time(x.data(), T, C, w.data(), b.data(), k, y.data(), arena);
  EXPECT_LT(max_diff(y, ref), 1e-5);
  EXPECT_EQ(arena.mark(), 0u) << "the transposed taps are returned to the arena";
}

TEST(Ops, LinearRowAndLerpRows) {
  const int N = 7, K = 11, R = 3;
  auto w = randv(static_cast<size_t>(N) * K, 60), b = randv(N, 61), x = randv(K, 62);
  std::vector<float> y(N);
  linear_row(w.data(), b.data(), N, K, x.data(), y.data());
  std::vector<double> ref(N);
  for (int j = 0; j < N; ++j) {
    ref[j] = b[j];
    for (int i = 0; i < K; ++i) ref[j] += double(w[j * K + i]) * x[i];
  }
  EXPECT_LT(max_diff(y, ref), 1e-5);
  auto out = randv(static_cast<size_t>(R) * N, 63), a = randv(out.size(), 64);
  std::vector<double> mixed(out.size());
  for (int r = 0; r < R; ++r)
    for (int j = 0; j < N; ++j) mixed[r * N + j] = out[r * N + j] + double(y[j]) * (a[r * N + j] - out[r * N + j]);
  lerp_rows(out.data(), a.data(), y.data(), R, N);
  EXPECT_LT(max_diff(out, mixed), 1e-5);
}

TEST(Ops, UniqueRowsAreComputedOnceAndSpreadBack) {
  // Rows 1, 3 and 4 carry the same key as an earlier row; 0, 2 and 5 are their own.
  const std::vector<int> key = {7, 7, 8, 8, 7, 9};
  const int B = static_cast<int>(key.size());
  std::vector<int> slot(B), first(B);
  const int U = unique_rows(B, slot.data(), first.data(), [&](int b, int f) { return key[b] == key[f]; });
  ASSERT_EQ(U, 3);
  EXPECT_EQ(std::vector<int>(first.begin(), first.begin() + U), (std::vector<int>{0, 2, 5}));
  EXPECT_EQ(slot, (std::vector<int>{0, 0, 1, 1, 0, 2}));
  const size_t row = 4;
  std::vector<float> x(B * row, -1.0f);
  for (int u = 0; u < U; ++u)
    for (size_t i = 0; i < row; ++i) x[u * row + i] = static_cast<float>(key[first[u]] * 10 + i);
  spread_rows(x.data(), slot.data(), B, row);
  for (int b = 0; b < B; ++b)
    for (size_t i = 0; i < row; ++i) EXPECT_EQ(x[b * row + i], static_cast<float>(key[b] * 10 + i)) << "row " << b;
}

TEST(Ops, EmbeddingsMatchTheirDefinitions) {
  const int B = 2, d = 8, Ei = 3, Ee = 2;
  const float t[B] = {0.0f, 417.0f};
  std::vector<float> pe(B * d);
  timestep_embedding(t, B, d, pe.data());
  for (int b = 0; b < B; ++b)
    for (int i = 0; i < d / 2; ++i) {
      const double f = std::exp(2.0 * i * -std::log(10000.0) / d);
      EXPECT_NEAR(pe[b * d + 2 * i], std::sin(t[b] * f), 2e-4);
      EXPECT_NEAR(pe[b * d + 2 * i + 1], std::cos(t[b] * f), 2e-4);
    }
  auto ide = randv(4 * Ei, 70), emo = randv(3 * Ee, 71);
  const int identity[B] = {3, 1}, emotion[B] = {0, 2};
  const float keep[B] = {1.0f, 0.0f};
  std::vector<float> m(B * Ei * Ee, 5.0f);
  style_matrix(ide.data(), Ei, identity, emo.data(), Ee, emotion, keep, B, m.data());
  for (int i = 0; i < Ei; ++i)
    for (int j = 0; j < Ee; ++j) {
      EXPECT_FLOAT_EQ(m[i * Ee + j], ide[3 * Ei + i] * emo[0 * Ee + j]);
      EXPECT_EQ(m[Ei * Ee + i * Ee + j], 0.0f);  // keep 0: the unconditional style
    }
}
