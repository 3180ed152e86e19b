// Retrieval-augmented sampling (#32) on real parts: the shipped BEAT2 library, the library's own
// ExemplarRetriever and the Generator on the shipped model (a random-weight model's final
// estimate ignores its input, so only a trained one can show inpaint and init pulling). Off and strength 0 give
// the same bytes; a rising strength brings the output closer to the retrieved capture; offline
// and live pipelines both retrieve through the Generator; bad settings are one-line errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/io/audio_io.h"
#include "runtime/model/generator.h"
#include "runtime/model/model.h"
#include "runtime/model/sampler_resolve.h"
#include "runtime/motion/representation.h"
#include "runtime/retrieval/exemplar_retriever.h"
#include "runtime/retrieval/library.h"
#include "runtime/stream/audio_source.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/thread_pool.h"
#include "tests/stream/stream_test_util.h"

using namespace motus;

namespace {

const std::string kModel = std::string(MOTUS_SOURCE_DIR) + "/assets/models/default.safetensors";
const std::string kShippedLibrary = std::string(MOTUS_SOURCE_DIR) + "/assets/library/beat2.safetensors";

struct Fixture {
  std::shared_ptr<const Model> model = Model::load(kModel);
  std::shared_ptr<const Library> lib = Library::load(kShippedLibrary);
  ExemplarRetriever retriever{lib, model->config()};
  ThreadPool pool{1};
  Generator gen{*model, pool, GeneratorOptions{1, 64}};
  std::vector<float> feats;
  WindowRequest req;
  explicit Fixture(int frames = 48) {
    // Speech of a take with speech, from frame 200: a query whose nearest window is that capture.
    int take = -1;
    for (int t = 0; t < static_cast<int>(lib->takes().size()) && take < 0; ++t)
      if (lib->takes()[t].has_speech()) take = t;
    const auto sp = lib->speech(take);
    feats.assign(sp.begin() + 200L * kFeatureDim, sp.begin() + (200L + frames) * kFeatureDim);
    req.features = feats.data();
    req.frames = frames;
    req.identity = 0;  // beat2_scott: the library's speaker
    req.seed = 7;
  }
  std::vector<float> run(Retrieval mode, float strength, int steps = 4) {
    SamplerRequest r;
    r.steps = steps;
    r.guidance = 1.0f;
    r.retrieval = mode;
    r.retrieval_strength = strength;
    SamplerSettings s = resolve_sampler(&model->config(), false, r);
    s.exemplars = &retriever;
    return gen.generate(std::span<const WindowRequest>(&req, 1), s)[0];
  }
  std::vector<float> exemplar() {
    std::vector<float> rows(static_cast<size_t>(req.frames) * kRepDim);
    std::vector<uint8_t> parts(model->config().n_parts());
    EXPECT_TRUE(retriever.retrieve(req, rows.data(), parts.data()));
    return rows;
  }
};

// Mean squared difference over the joint-rotation columns (the root's rates are left out: the
// representation's root columns are in other units).
double distance(const std::vector<float>& a, const std::vector<float>& b) {
  double d = 0;
  long n = 0;
  for (size_t e = 0; e < a.size(); ++e) {
    if (static_cast<int>(e % kRepDim) < kRootColumns) continue;
    d += (a[e] - b[e]) * (a[e] - b[e]);
    ++n;
  }
  return d / static_cast<double>(n);
}

}  // namespace

TEST(RetrievalSampling, StrengthZeroIsOff) {
  Fixture f;
  const std::vector<float> off = f.run(Retrieval::Off, 0.0f);
  for (Retrieval m : {Retrieval::Inpaint, Retrieval::Guide, Retrieval::Init}) {
    const std::vector<float> zero = f.run(m, 0.0f);
    ASSERT_EQ(zero.size(), off.size());
    EXPECT_EQ(std::memcmp(zero.data(), off.data(), sizeof(float) * off.size()), 0) << retrieval_name(m);
    EXPECT_NE(f.run(m, 0.5f), off) << retrieval_name(m) << " at 0.5 changed nothing";
  }
}

TEST(RetrievalSampling, TheOutputMovesTowardTheRetrievedCaptureAsStrengthRises) {
  Fixture f;
  const std::vector<float> ref = f.exemplar();
  for (Retrieval m : {Retrieval::Inpaint, Retrieval::Guide, Retrieval::Init}) {
    const double d0 = distance(f.run(m, 0.0f), ref), d5 = distance(f.run(m, 0.5f), ref),
                 d1 = distance(f.run(m, 1.0f), ref);
    EXPECT_LT(d5, d0) << retrieval_name(m);
    EXPECT_LT(d1, d5) << retrieval_name(m);
  }
  EXPECT_GT(f.gen.stats().retrievals, 0);
}

TEST(RetrievalSampling, TheRetrievedWindowIsTheNearestCaptureOfTheRequestedSpeakerOnly) {
  Fixture f;
  // The query is the library's own speech at frame 200 of its first take with speech: it finds it.
  const std::vector<float> ref = f.exemplar();
  int take = -1;
  for (int t = 0; t < static_cast<int>(f.lib->takes().size()) && take < 0; ++t)
    if (f.lib->takes()[t].has_speech()) take = t;
  const float* own = f.lib->motion(take).data() + 200L * kRepDim;
  EXPECT_EQ(std::memcmp(ref.data(), own, sizeof(float) * ref.size()), 0);
  // Excluding that take sends the search elsewhere.
  ExemplarRetriever without(f.lib, f.model->config(), f.lib->takes_named(f.lib->takes()[take].group));
  std::vector<float> rows(ref.size());
  std::vector<uint8_t> parts(f.model->config().n_parts());
  ASSERT_TRUE(without.retrieve(f.req, rows.data(), parts.data()));
  EXPECT_NE(std::memcmp(rows.data(), own, sizeof(float) * ref.size()), 0);
  // Another identity has no capture in this library: nothing is retrieved, and a stream that
  // asks for it is refused in one line naming the library.
  WindowRequest other = f.req;
  other.identity = 1;  // zeggs_actress
  EXPECT_FALSE(f.retriever.retrieve(other, rows.data(), parts.data()));
  try {
    f.retriever.check_identity(1);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(kShippedLibrary), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("zeggs_actress"), std::string::npos) << e.what();
  }
}

// A live stream's windows (32 frames, 28 known, every 2 frames) follow one piece of capture for
// at least kMinFollow frames, and blend into it from where the stream's motion was: the first
// free frame starts near the known motion, and the gap fades with stream time.
TEST(RetrievalSampling, AStreamFollowsOnePieceOfCaptureAndBlendsIntoIt) {
  constexpr int T = 32, C = 28, hop = 2;
  Fixture f(T);
  const auto& m = f.model->config();
  std::vector<float> known(static_cast<size_t>(T) * kRepDim, 0.0f);  // a motion far from the capture
  for (size_t e = 0; e < known.size(); ++e) known[e] = f.lib->motion(0)[e % kRepDim] + 0.5f;
  std::vector<uint8_t> mask(T, 0);
  std::fill(mask.begin(), mask.begin() + C, 1);
  ExemplarCursor cursor;
  WindowRequest r = f.req;
  r.known = known.data();
  r.known_mask = mask.data();
  r.cursor = &cursor;
  std::vector<float> rows(known.size()), raw(known.size());
  std::vector<uint8_t> parts(m.n_parts());
  // The first window picks what the search picks (the query is the library's own speech at 200).
  r.stream_frame = 1000;
  ASSERT_TRUE(f.retriever.retrieve(r, rows.data(), parts.data()));
  EXPECT_EQ(cursor.stream_frame, 1000);
  EXPECT_EQ(cursor.picked_at, 1000);
  EXPECT_EQ(cursor.library_frame, 200);
  ASSERT_EQ(cursor.offset.size(), static_cast<size_t>(kRepDim));
  const float* cap = f.lib->motion(cursor.take).data() + 200L * kRepDim;
  auto gap = [&](const float* a, const float* b) {
    double d = 0;
    for (int j = kRootColumns; j < kRepDim; ++j) d += (a[j] - b[j]) * (a[j] - b[j]);
    return std::sqrt(d);
  };
  // Its first free frame is nearer the known motion's last frame than the capture's own pose is.
  EXPECT_LT(gap(rows.data() + C * kRepDim, known.data() + (C - 1) * kRepDim),
            0.5 * gap(cap + C * kRepDim, known.data() + (C - 1) * kRepDim));
  // The next windows continue the same capture, moved on by the hop, even on speech from
  // elsewhere, until kMinFollow frames have passed; the gap to the capture shrinks with time.
  const int take = cursor.take;
  double last = gap(rows.data() + C * kRepDim, cap + C * kRepDim);
  const long speech_frames = static_cast<long>(f.lib->speech(take).size()) / kFeatureDim;
  for (int w = 1; w * hop < ExemplarRetriever::kMinFollow; ++w) {
    r.stream_frame = 1000 + w * hop;
    const long from = 200L + (37L * w) % (speech_frames - 200 - T);  // speech from elsewhere in the take
    std::vector<float> shifted(f.lib->speech(take).begin() + from * kFeatureDim,
                               f.lib->speech(take).begin() + (from + T) * kFeatureDim);
    r.features = shifted.data();
    ASSERT_TRUE(f.retriever.retrieve(r, rows.data(), parts.data()));
    EXPECT_EQ(cursor.take, take);
    EXPECT_EQ(cursor.library_frame, 200 + w * hop) << "window " << w;
    EXPECT_EQ(cursor.picked_at, 1000);
    const float* now = f.lib->motion(take).data() + (200L + w * hop) * kRepDim;
    const double g = gap(rows.data() + C * kRepDim, now + C * kRepDim);
    if (last > 1e-3) EXPECT_LT(g, last) << "window " << w;  // until it has faded to nothing
    EXPECT_LE(g, last + 1e-6) << "window " << w;
    last = g;
  }
  // Far on in stream time the gap has faded: the rows are the capture's.
  r.features = f.feats.data();
  r.stream_frame = 1000 + 400;
  cursor.library_frame = 200 - (r.stream_frame - cursor.stream_frame);  // as if it had followed: on at 200
  ASSERT_TRUE(f.retriever.retrieve(r, rows.data(), parts.data()));
  ASSERT_EQ(cursor.library_frame, 200);
  EXPECT_LT(gap(rows.data() + C * kRepDim, cap + C * kRepDim), 1e-3);
  // Without a cursor (one window, a completion) the gap is closed in the window itself.
  r.cursor = nullptr;
  ASSERT_TRUE(f.retriever.retrieve(r, raw.data(), parts.data()));
  EXPECT_LT(gap(raw.data() + C * kRepDim, known.data() + (C - 1) * kRepDim),
            0.5 * gap(cap + C * kRepDim, known.data() + (C - 1) * kRepDim));
}

// The distance of one place is the search's own for it.
TEST(RetrievalSampling, OnePlacesDistanceIsTheSearchs) {
  Fixture f(32);
  WindowQuery q;
  q.on = MatchOn::Speech;
  q.descriptors = f.feats.data();
  q.frames = 32;
  q.k = 8;
  q.speaker = "beat2_scott";
  q.min_gap = 16;
  const auto found = f.lib->search(q);
  ASSERT_EQ(found.size(), 8u);
  for (const WindowMatch& w : found)
    EXPECT_NEAR(window_distance(f.lib->index(MatchOn::Speech), q, w.take, w.start), w.distance,
                1e-3 * (1.0 + w.distance));
  EXPECT_LT(window_distance(f.lib->index(MatchOn::Speech), q, found[0].take, 1 << 30), 0.0f);
}

TEST(RetrievalSampling, BadSettingsAreOneLineErrorsNamingTheParameter) {
  Fixture f;
  auto message = [](auto fn) {
    try {
      fn();
    } catch (const UserError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  SamplerRequest r;
  r.retrieval_strength = 1.5f;
  EXPECT_NE(message([&] { resolve_sampler(&f.model->config(), false, r); }).find("retrieval-strength"), std::string::npos);
  r.retrieval_strength = std::nanf("");
  EXPECT_NE(message([&] { resolve_sampler(&f.model->config(), false, r); }).find("retrieval-strength"), std::string::npos);
  EXPECT_NE(message([] { parse_retrieval("rag", "--retrieval"); }).find("--retrieval"), std::string::npos);
  SamplerRequest on;
  on.steps = 2;
  on.retrieval = Retrieval::Guide;
  const SamplerSettings s = resolve_sampler(&f.model->config(), false, on);  // no exemplars
  const std::string m = message([&] { f.gen.generate(std::span<const WindowRequest>(&f.req, 1), s); });
  EXPECT_NE(m.find("retrieval"), std::string::npos) << m;
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  PipelineOptions o;
  o.sampler = on;
  EXPECT_NE(message([&] { Pipeline p(test::tiny_model(), o); }).find("library"), std::string::npos);
  // The resolver's default for a file that sets none: off, whatever strength the model carries.
  ModelConfig plain = f.model->config();
  plain.retrieval = Retrieval::Off;
  EXPECT_EQ(resolve_sampler(&plain, false, {}).retrieval, Retrieval::Off);
  EXPECT_EQ(resolve_sampler(&plain, false, {}).retrieval_strength, 0.0f);
  // The shipped file carries the cross-validation's choice (MODEL_CARD.md), offline and live ...
  for (bool live : {false, true}) {
    EXPECT_EQ(resolve_sampler(&f.model->config(), live, {}).retrieval, Retrieval::Inpaint);
    EXPECT_EQ(resolve_sampler(&f.model->config(), live, {}).retrieval_strength, 0.5f);
  }
  // ... which steps aside in a Pipeline given no capture, where asked-for retrieval is refused.
  EXPECT_EQ(message([&] { Pipeline p(f.model, PipelineOptions{}); }), "no error");
  // A model file's own default (motus.config 'retrieval', 'retrieval_strength') is what unset means.
  ModelConfig c = f.model->config();
  c.retrieval = Retrieval::Inpaint;
  c.retrieval_strength = 0.25f;
  EXPECT_EQ(resolve_sampler(&c, true, {}).retrieval, Retrieval::Inpaint);
  EXPECT_EQ(resolve_sampler(&c, true, {}).retrieval_strength, 0.25f);
  SamplerRequest off;
  off.retrieval = Retrieval::Off;
  EXPECT_EQ(resolve_sampler(&c, true, off).retrieval, Retrieval::Off);
}

// Offline and live windows both reach the retrieval through the Generator the scheduler shares.
TEST(RetrievalSampling, OfflineAndLivePipelinesRetrieveOnTheSamePath) {
  auto model = test::tiny_model();
  auto lib = std::shared_ptr<const Library>(Library::load(kShippedLibrary));
  std::vector<float> audio = load_audio_16k(test::sample_speech());
  audio.resize(static_cast<size_t>(2.5 * kAudioRate));
  for (PipelineMode mode : {PipelineMode::kOffline, PipelineMode::kLive}) {
    PipelineOptions o = mode == PipelineMode::kLive ? test::tiny_live_options() : PipelineOptions{};
    o.mode = mode;
    o.threads = 1;
    o.sampler.steps = 2;
    o.sampler.retrieval = Retrieval::Inpaint;
    o.sampler.retrieval_strength = 0.5f;
    o.exemplars = std::make_shared<ExemplarRetriever>(lib, model->config());
    Pipeline p(model, o);
    if (mode == PipelineMode::kLive) {
      test::feed_realtime(p, audio);
    } else {
      p.feed_audio(audio.data(), audio.size(), kAudioRate, 0.0);
      p.finish();
    }
    const PipelineStats st = p.stats();
    EXPECT_EQ(st.retrieval, "inpaint");
    EXPECT_GT(st.windows, 0);
    EXPECT_GE(st.retrieval_windows, st.windows) << (mode == PipelineMode::kLive ? "live" : "offline");
    EXPECT_GT(st.retrieval_cpu_ms_per_window, 0.0);
    std::printf("retrieval %s: %lld windows, %.3f ms thread CPU per window\n",
                mode == PipelineMode::kLive ? "live" : "offline", static_cast<long long>(st.retrieval_windows),
                st.retrieval_cpu_ms_per_window);
  }
}
