// Live style changes on the real engine (tiny random-weight model in tests/data), replayed in
// real time: a guidance change and hotkey actions reach the windows launched after them and
// only those, through the same LiveStyle object `motus live --hotkeys` uses.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <mutex>
#include <thread>

#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/scheduler_model.h"
#include "runtime/vtuber/live_style.h"
#include "tests/stream/stream_test_util.h"
#include "tests/support/wrapped_model.h"

using namespace motus;

namespace {

std::shared_ptr<const Model> tiny() {
  static auto m = load_model_shared(std::string(MOTUS_TEST_DATA) + "/stream_tiny_random.safetensors");
  return m;
}

// The real generator, recording each window's style and guidance as it is generated.
class Recording : public motus::test::WrappedModel {
 public:
  struct Call {
    int emotion, identity;
    float guidance;
  };
  explicit Recording(std::unique_ptr<WindowModel> inner) : WrappedModel(std::move(inner)) {}
  std::vector<std::vector<float>> generate(std::span<const WindowRequest> r, const SamplerSettings& s) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      for (const auto& w : r) calls_.push_back({w.emotion, w.identity, s.guidance});
    }
    return inner_->generate(r, s);
  }
  std::vector<Call> calls() const {
    std::lock_guard<std::mutex> lock(mu_);
    return calls_;
  }

 private:
  mutable std::mutex mu_;
  std::vector<Call> calls_;
};

PipelineOptions live_options(float guidance) {
  PipelineOptions o;
  o.mode = PipelineMode::kLive;
  o.threads = 1;
  o.sampler.steps = 2;
  o.sampler.guidance = guidance;
  o.live = {24, 12, 4, 4, 0.6};
  return o;
}

// `seconds` of the sample speech at wall-clock pace; `at_half` runs halfway through.
void feed_realtime(Pipeline& p, double seconds, const std::function<void()>& at_half) {
  std::vector<float> a = load_audio_16k(std::string(MOTUS_SOURCE_DIR) + "/assets/samples/beat2_scott_excerpt.wav");
  a.resize(static_cast<size_t>(seconds * kAudioRate));
  const size_t chunk = 320;
  const double t0 = now_seconds();
  bool fired = false;
  for (size_t i = 0; i < a.size(); i += chunk) {
    const size_t n = std::min(chunk, a.size() - i);
    const double t = t0 + static_cast<double>(i) / kAudioRate;
    sleep_until_seconds(t + static_cast<double>(n) / kAudioRate);
    p.feed_audio(a.data() + i, n, kAudioRate, t);
    if (!fired && i >= a.size() / 2) {
      at_half();
      fired = true;
    }
  }
  p.finish();
}

// Every call before the first one matching `changed` keeps the old value; from it on, all match.
template <class Pred>
size_t switch_point(const std::vector<Recording::Call>& calls, Pred changed) {
  size_t k = 0;
  while (k < calls.size() && !changed(calls[k])) ++k;
  for (size_t j = k; j < calls.size(); ++j) EXPECT_TRUE(changed(calls[j])) << "window " << j << " went back";
  return k;
}

}  // namespace

TEST(LiveStyle, GuidanceChangeAppliesFromTheNextWindow) {
  auto rec = std::make_unique<Recording>(make_generator_model(tiny(), 1, 1, 24));
  Recording* r = rec.get();
  Pipeline p(std::move(rec), live_options(3.0f));
  EXPECT_FLOAT_EQ(p.guidance(), 3.0f);
  EXPECT_THROW(p.set_guidance(-0.5f), ArgumentError);
  EXPECT_THROW(p.set_guidance(std::nanf("")), ArgumentError);
  EXPECT_THROW(p.set_guidance(Pipeline::kMaxGuidance + 1), ArgumentError);
  feed_realtime(p, 3.0, [&] { p.set_guidance(1.25f); });
  EXPECT_FLOAT_EQ(p.guidance(), 1.25f);
  // The warm-up window and the windows before the change sample with 3.0, the rest with 1.25.
  const auto calls = r->calls();
  ASSERT_GE(calls.size(), 4u);
  EXPECT_FLOAT_EQ(calls.front().guidance, 3.0f);
  const size_t k = switch_point(calls, [](const Recording::Call& c) { return c.guidance == 1.25f; });
  EXPECT_GT(k, 1u);
  EXPECT_LT(k, calls.size());
  for (size_t j = 0; j < k; ++j) EXPECT_FLOAT_EQ(calls[j].guidance, 3.0f);
}

TEST(LiveStyle, OfflineGuidanceIsFixedAtConstruction) {
  PipelineOptions o;
  o.threads = 1;
  Pipeline p(tiny(), o);
  EXPECT_THROW(p.set_guidance(2.0f), ArgumentError);
  EXPECT_THROW(p.set_smoothing(2.0), ArgumentError);
}

TEST(LiveStyle, SmoothingChangeAppliesFromTheNextPose) {
  // The random-weight model's raw motion is noise: filtered at 2 Hz it barely moves from frame to
  // frame; turned off halfway, the steps jump up at once.
  PipelineOptions o = live_options(3.0f);
  o.smooth_hz = 2.0;
  Pipeline p(tiny(), o);
  test::Collect c;
  p.add_sink(&c);
  EXPECT_EQ(p.smoothing(), 2.0);
  EXPECT_THROW(p.set_smoothing(15.0), ArgumentError);
  EXPECT_THROW(p.set_smoothing(std::nan("")), ArgumentError);
  EXPECT_EQ(p.smoothing(), 2.0);
  double t_switch = 0;
  feed_realtime(p, 4.0, [&] {
    t_switch = now_seconds();
    p.set_smoothing(0.0);
  });
  // Poses published after the call are unfiltered (the tick picks the change up at its next pose).
  size_t switched = 0;
  while (switched < c.poses.size() && c.poses[switched].publish_time < t_switch) ++switched;
  EXPECT_EQ(p.smoothing(), 0.0);
  EXPECT_EQ(p.stats().smooth_hz, 0.0);
  ASSERT_GT(switched, 40u);
  ASSERT_GT(c.poses.size(), switched + 40);
  auto mean_step = [&](size_t from, size_t to) {
    double sum = 0;
    for (size_t f = from + 1; f < to; ++f) sum += test::pose_step_mean(c.poses[f - 1].pose, c.poses[f].pose);
    return sum / static_cast<double>(to - from - 1);
  };
  // Model frames only: the idle pose before the speech is still either way.
  size_t first_model = 0;
  while (first_model < c.poses.size() && c.poses[first_model].source != PoseSource::kModel) ++first_model;
  ASSERT_LT(first_model + 20, switched);
  const double before = mean_step(first_model + 10, switched - 5);
  const double after = mean_step(switched + 10, c.poses.size() - 5);
  EXPECT_GT(after, 2.0 * before) << "before " << before << " after " << after;
}

TEST(LiveStyle, HotkeyActionsResolveNamesAndStepGuidance) {
  auto rec = std::make_unique<Recording>(make_generator_model(tiny(), 1, 1, 24));
  Recording* r = rec.get();
  Pipeline p(std::move(rec), live_options(3.0f));
  vtuber::LiveStyle style(p, 0, 0);
  const auto cfg = vtuber::parse_hotkey_config(R"({"bindings": [
      {"device": "streamdeck", "key": 0, "emotion": "happy", "identity": "bandai"},
      {"device": "gamepad", "button": 6, "guidance_step": -0.5}]})", "keys.json");
  EXPECT_NO_THROW(style.check(cfg, "keys.json"));
  // A name the model does not have fails at start, naming the file and the binding.
  const auto bad = vtuber::parse_hotkey_config(R"({"bindings": [{"device": "gamepad", "button": 1, "emotion": "smug"}]})", "bad.json");
  try {
    style.check(bad, "bad.json");
    ADD_FAILURE() << "unknown emotion accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("binding 0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("smug"), std::string::npos) << e.what();
  }
  const int happy = p.emotion_index("happy"), bandai = p.identity_index("bandai");
  ASSERT_GT(happy, 0);
  ASSERT_GT(bandai, 0);
  feed_realtime(p, 3.0, [&] {
    for (int key : {0}) for (const auto& a : cfg.lookup(vtuber::HotkeyDevice::kStreamDeck, key)) style.apply(a);
    // Three presses of the step button: 3.0 -> 1.5.
    for (int i = 0; i < 3; ++i) for (const auto& a : cfg.lookup(vtuber::HotkeyDevice::kGamepad, 6)) style.apply(a);
  });
  EXPECT_EQ(style.emotion(), happy);
  EXPECT_EQ(style.identity(), bandai);
  EXPECT_FLOAT_EQ(p.guidance(), 1.5f);
  const auto calls = r->calls();
  ASSERT_GE(calls.size(), 4u);
  EXPECT_EQ(calls.front().emotion, 0);
  const size_t k = switch_point(calls, [&](const Recording::Call& c) {
    return c.emotion == happy && c.identity == bandai && c.guidance == 1.5f;
  });
  EXPECT_GT(k, 1u);
  EXPECT_LT(k, calls.size());
  // A step never leaves 0..max.
  vtuber::HotkeyAction down;
  down.guidance_step = -100.0f;
  style.apply(down);
  EXPECT_FLOAT_EQ(p.guidance(), 0.0f);
}
