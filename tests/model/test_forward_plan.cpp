// The forward plan (runtime/model/forward_plan.h) against what the graph really runs: a forward
// of the shipped model and of the tiny test model, traced op by op, must issue exactly the
// planned matrix products and attentions (as multisets: the per-window loops interleave), and
// the FLOPs the runtime reports must be the plan's.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <tuple>
#include <vector>

#include "runtime/model/forward_plan.h"
#include "runtime/model/graph.h"
#include "runtime/model/model.h"
#include "runtime/thread_pool.h"

namespace {

using Key = std::tuple<int, int, int, int, int, int>;  // kind, then the op's dimensions

std::vector<Key> traced(const motus::Model& model, int B, int T, bool inpainting) {
  const auto& c = model.config();
  motus::Graph graph(model);
  std::mt19937 g(3);
  std::normal_distribution<float> nd;
  std::vector<float> x(static_cast<size_t>(B) * T * c.rep_dim), a(static_cast<size_t>(B) * T * c.audio_dim);
  for (auto& v : x) v = nd(g);
  for (auto& v : a) v = nd(g);
  std::vector<float> t(B, 500.0f), keep(B, 1.0f);
  std::vector<int> emo(B, 0), id(B, 0);
  std::vector<float> known(x.size(), 0.1f), part(static_cast<size_t>(B) * T * c.n_parts(), 1.0f);
  motus::ThreadPool pool(2);
  motus::Arena arena(graph.scratch_bytes(B, T));
  std::vector<motus::Arena> scratch(pool.size());
  for (auto& s : scratch) s.reserve(sizeof(float) * graph.worker_scratch_floats(T));
  std::vector<motus::ops::OpRecord> trace;
  motus::ops::OpContext ctx{pool, scratch, &trace};
  motus::ForwardInputs in;
  in.batch = B, in.frames = T, in.x_t = x.data(), in.t = t.data(), in.audio = a.data();
  in.emotion = emo.data(), in.identity = id.data(), in.keep = keep.data();
  if (inpainting) in.known = known.data(), in.known_part = part.data();
  std::vector<float> out(x.size());
  graph.forward(in, out.data(), arena, ctx);
  std::vector<Key> keys;
  for (const auto& r : trace)
    keys.push_back(r.attention ? Key{1, r.B, r.H, r.dh, r.Lq, r.Lk} : Key{0, r.M, r.K, r.N, 0, 0});
  std::sort(keys.begin(), keys.end());
  return keys;
}

std::vector<Key> planned(const motus::ForwardPlan& p) {
  std::vector<Key> keys;
  for (const auto& m : p.matmuls)
    for (int i = 0; i < m.count; ++i) keys.push_back({0, m.M, m.K, m.N, 0, 0});
  for (const auto& a : p.attentions) keys.push_back({1, a.batch, a.heads, a.head_dim, a.Lq, a.Lk});
  std::sort(keys.begin(), keys.end());
  return keys;
}

double traced_flops(const std::vector<Key>& keys) {
  double f = 0;
  for (const auto& [kind, a, b, c, d, e] : keys)
    f += kind == 0 ? 2.0 * a * b * c : 4.0 * a * b * c * static_cast<double>(d) * e;
  return f;
}

const std::string kShipped = std::string(MOTUS_SOURCE_DIR) + "/assets/models/default.safetensors";
const std::string kTiny = std::string(MOTUS_SOURCE_DIR) + "/tests/model/data/tiny_random.safetensors";

}  // namespace

TEST(ForwardPlan, GraphIssuesExactlyThePlannedOps) {
  for (const std::string& path : {kShipped, kTiny}) {
    const auto model = motus::Model::load(path);
    for (const auto [B, T] : {std::pair{2, 37}, std::pair{1, 60}}) {
      SCOPED_TRACE(path + " B=" + std::to_string(B) + " T=" + std::to_string(T));
      const auto ran = traced(*model, B, T, false);
      EXPECT_EQ(ran, planned(motus::plan_forward(model->config(), B, T, false, false)));
      // The heavy-only plan is the full one less the token products (M = batch).
      const auto heavy = motus::plan_forward(model->config(), B, T);
      EXPECT_LT(heavy.matmuls.size(), motus::plan_forward(model->config(), B, T, false, false).matmuls.size());
      // The FLOPs the generator reports per window are the heavy plan's.
      EXPECT_DOUBLE_EQ(model->flops_per_forward(T) * B, heavy.flops());
      EXPECT_DOUBLE_EQ(motus::forward_flops(model->config(), B, T, true, false),
                       motus::plan_forward(model->config(), B, T, true, false).flops());
      EXPECT_NEAR(heavy.flops(), traced_flops(ran), 0.01 * traced_flops(ran));
    }
  }
}

TEST(ForwardPlan, InpaintingAddsTheKnownContextProducts) {
  const auto model = motus::Model::load(kShipped);
  const auto& c = model->config();
  const auto ran = traced(*model, 2, 41, true);
  EXPECT_EQ(ran, planned(motus::plan_forward(c, 2, 41, true, false)));
  EXPECT_NE(ran, planned(motus::plan_forward(c, 2, 41, false, false)));
}

// Guidance's unconditional half with the speech dropped: sequences with no speech and no style
// at the same step run the audio branch once (the audio attentions, dh = audio width / heads,
// see one batch per distinct group), and the forward's output is unchanged by the sharing.
TEST(ForwardPlan, BlankAudioSequencesShareOneAudioBranch) {
  const auto model = motus::Model::load(kShipped);
  const auto& c = model->config();
  motus::Graph graph(*model);
  const int B = 8, T = 45;
  std::mt19937 g(5);
  std::normal_distribution<float> nd;
  std::vector<float> x(static_cast<size_t>(B) * T * c.rep_dim), a(static_cast<size_t>(B) * T * c.audio_dim);
  for (auto& v : x) v = nd(g);
  for (auto& v : a) v = nd(g);
  std::vector<float> keep = {1, 1, 1, 1, 0, 0, 0, 0}, present = keep;
  std::vector<int> emo = {0, 1, 2, 3, 0, 1, 2, 3}, id(B, 0);
  motus::ThreadPool pool(2);
  motus::Arena arena(graph.scratch_bytes(B, T));
  std::vector<motus::Arena> scratch(pool.size());
  for (auto& s : scratch) s.reserve(sizeof(float) * graph.worker_scratch_floats(T));
  auto run = [&](const std::vector<float>& t, int& audio_batch) {
    std::vector<motus::ops::OpRecord> trace;
    motus::ops::OpContext ctx{pool, scratch, &trace};
    motus::ForwardInputs in;
    in.batch = B, in.frames = T, in.x_t = x.data(), in.t = t.data(), in.audio = a.data();
    in.emotion = emo.data(), in.identity = id.data(), in.keep = keep.data(), in.audio_present = present.data();
    std::vector<float> out(x.size());
    graph.forward(in, out.data(), arena, ctx);
    audio_batch = 0;
    for (const auto& r : trace)
      if (r.attention && r.dh == c.audio_width / c.audio_heads) audio_batch = r.B;
    return out;
  };
  int shared = 0, split = 0;
  const auto out_shared = run(std::vector<float>(B, 600.0f), shared);
  EXPECT_EQ(shared, 5);  // 4 with speech + 1 for the 4 blank ones
  std::vector<float> t2(B, 600.0f);
  t2[7] = 300.0f;  // another step: its own run
  run(t2, split);
  EXPECT_EQ(split, 6);
  // Each window forwarded on its own gives the same numbers as the shared batch.
  for (int b = 0; b < B; b += 3) {
    motus::Arena one_arena(graph.scratch_bytes(1, T));
    motus::ops::OpContext ctx{pool, scratch};
    motus::ForwardInputs in;
    const float t1 = 600.0f;
    in.batch = 1, in.frames = T, in.x_t = x.data() + static_cast<long>(b) * T * c.rep_dim, in.t = &t1;
    in.audio = a.data() + static_cast<long>(b) * T * c.audio_dim;
    in.emotion = &emo[b], in.identity = &id[b], in.keep = &keep[b], in.audio_present = &present[b];
    std::vector<float> out(static_cast<size_t>(T) * c.rep_dim);
    graph.forward(in, out.data(), one_arena, ctx);
    EXPECT_TRUE(std::equal(out.begin(), out.end(), out_shared.begin() + static_cast<long>(b) * T * c.rep_dim))
        << "sequence " << b;
  }
}
