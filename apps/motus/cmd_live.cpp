// `motus live`: speech from a microphone, stdin or a file replayed in real time -> poses at
// 30 Hz, to a BVH, a window, a VMC receiver; latency and deadline misses to --stats-json.
// The capture thread only reads and feeds (never waits on the model); the main thread shows
// the window or waits for the end of the speech. With --avatar, the window and the VMC stream
// show the motion retargeted onto that avatar's rest pose and proportions (Ceres solver);
// --hotkeys binds Stream Deck keys / gamepad buttons to style changes. --render-offscreen draws
// every pose headless on its own thread (the real CPU cost of a renderer, for latency runs).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <thread>

#include <sys/stat.h>

#include <spdlog/spdlog.h>

#include "checks.h"
#include "cli.h"
#include "live_offscreen.h"
#include "live_stats_log.h"
#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/motion/bvh.h"
#include "runtime/render/avatar_retarget.h"
#include "runtime/render/live_window.h"
#include "runtime/render/video.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "stats_json.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/window_plan.h"
#include "runtime/vtuber/hotkeys.h"
#include "runtime/vtuber/live_style.h"
#include "runtime/vtuber/vmc_sink.h"
#include "stream_cli.h"

namespace {

std::atomic<bool> g_stop{false};
void on_sigint(int) { g_stop.store(true); }

struct LiveArgs {
  std::string audio, mic = "__none__", out_bvh, stats_json, vmc, avatar, hotkeys, format = "s16le";
  double vmc_rate = 60.0;
  bool vmc_unbundled = false;
  std::string vmc_blend = "vrm0";
  std::string offscreen_size, offscreen_frames, stats_log;
  double stats_every = 60.0;
  bool realtime = false, window = false;
  std::string window_size;
  int stdin_rate = 0;
  motus::LiveWindowing live;
  motus::cli::StyleArgs style;
};

std::unique_ptr<motus::AudioSource> open_source(const LiveArgs& a) {
  using namespace motus;
  const int n = (!a.audio.empty()) + (a.mic != "__none__") + (a.stdin_rate != 0);
  if (n != 1) throw cli::UsageError("give exactly one of --audio F --realtime, --mic [DEVICE], --stdin RATE");
  if (!a.audio.empty()) {
    if (!a.realtime) throw cli::UsageError("--audio needs --realtime (use `motus render` for offline files)");
    return make_paced(open_audio_file(a.audio, 320));
  }
  if (a.stdin_rate != 0) {
    cli::check_int_range(a.stdin_rate, 8000, 192000, "--stdin");
    auto pcm = open_stdin_pcm(parse_pcm_format(a.format), a.stdin_rate, 1, 320);
    // A file redirected into stdin arrives all at once; live mode would overrun its input ring
    // and drop most of it. Such input is replayed at wall-clock speed, like --audio --realtime.
    struct stat st {};
    const bool regular = ::fstat(0, &st) == 0 && S_ISREG(st.st_mode);
    if (a.realtime || regular) {
      if (!a.realtime) spdlog::info("live: stdin is a file: replaying it in real time (as --realtime does)");
      return make_paced(std::move(pcm));
    }
    return pcm;
  }
  try {
    return open_microphone(a.mic == "default" ? "" : a.mic, 320);
  } catch (const NoInputDevice&) {
    throw RuntimeError("no audio input device found (PortAudio sees no capture device; use --audio FILE or pipe "
                       "raw PCM on stdin instead)");
  }
}

int run_live(const LiveArgs& a) {
  using namespace motus;
  // Every option, output path and input file is checked before the model loads or any audio
  // is read: a mistake fails in a second, not after the run.
  cli::check_output_file(a.out_bvh, "--out-bvh");
  cli::check_output_file(a.stats_json, "--stats-json");
  cli::check_output_file(a.stats_log, "--stats-log");
  cli::check_range(a.stats_every, 1, 86400, "--stats-every");
  cli::check_output_dir(a.offscreen_frames, "--frames-dir");
  int off_w = 0, off_h = 0;
  if (!a.offscreen_size.empty() || !a.offscreen_frames.empty())
    render::parse_size(a.offscreen_size.empty() ? "1280x720" : a.offscreen_size, off_w, off_h, "--render-offscreen");
  static_cast<const LivePlan&>(a.live).validate();
  cli::check_range(a.live.playout_delay, 0, 10, "--playout-delay");
  std::optional<vtuber::VmcOptions> vmc_target;
  if (!a.vmc.empty()) {
    vmc_target = vtuber::parse_vmc_target(a.vmc);
    cli::check_range(a.vmc_rate, 1, 240, "--vmc-rate");
    vmc_target->rate_hz = a.vmc_rate;
    vmc_target->bundle = !a.vmc_unbundled;
    vmc_target->blend_names = a.vmc_blend == "vrm1" ? vtuber::VmcOptions::BlendNames::kVrm1
                              : a.vmc_blend == "off" ? vtuber::VmcOptions::BlendNames::kOff
                                                     : vtuber::VmcOptions::BlendNames::kVrm0;
  }
  std::optional<vtuber::HotkeyConfig> hotkey_cfg;
  if (!a.hotkeys.empty()) hotkey_cfg = vtuber::load_hotkey_config(a.hotkeys);
  // The user's avatar: loaded once, for the window and for retargeting the VMC stream.
  std::optional<render::Avatar> avatar;
  RetargetSkeleton avatar_skel;
  if (!a.avatar.empty()) {
    cli::check_input_file(a.avatar, "avatar file");
    avatar = render::load_avatar(a.avatar);
    avatar_skel = render::retarget_skeleton(*avatar);
    // The Look* blends as this avatar maps a look onto its expressions.
    if (vmc_target && avatar->look_at == render::Avatar::LookAt::Expression) vmc_target->look_blends = avatar->look_ranges;
  }
  cli::check_style_args(a.style);
  auto source = open_source(a);

  PipelineOptions o;
  o.live = a.live;
  auto model = cli::configure_pipeline(o, a.style, PipelineMode::kLive);
  Pipeline p(model, o);
  cli::apply_style(p, a.style);
  vtuber::LiveStyle style(p, p.emotion_index(a.style.emotion), p.identity_index(a.style.identity));
  if (avatar) spdlog::info("live: retargeting onto {} ({} humanoid bones)", a.avatar, avatar_skel.size());

  cli::ClipSink clip;
  if (!a.out_bvh.empty()) p.add_sink(&clip);
  std::unique_ptr<vtuber::VmcSink> vmc;
  if (vmc_target) {
    const vtuber::VmcOptions& vo = *vmc_target;
    vmc = avatar ? std::make_unique<vtuber::VmcSink>(vo, avatar_skel) : std::make_unique<vtuber::VmcSink>(vo);
    p.add_sink(vmc.get());
    spdlog::info("live: sending VMC to {}:{}", vmc->options().host, vmc->options().port);
  }
  std::unique_ptr<cli::OffscreenLiveRender> offscreen;
  if (off_w > 0) {
    offscreen = std::make_unique<cli::OffscreenLiveRender>(a.avatar, off_w, off_h, a.offscreen_frames);
    p.add_sink(offscreen.get());
    spdlog::info("live: rendering offscreen at {}x{}{}", off_w, off_h,
                 a.offscreen_frames.empty() ? "" : " to " + a.offscreen_frames);
  }
  std::unique_ptr<cli::LiveStatsLog> stats_log;
  if (!a.stats_log.empty()) {
    stats_log = std::make_unique<cli::LiveStatsLog>(a.stats_log, a.stats_every);
    p.add_sink(stats_log.get());
  }
  std::unique_ptr<render::LiveWindow> win;
  if (a.window) {
    render::LiveWindowOptions wo;
    wo.avatar = a.avatar;
    if (!a.window_size.empty()) render::parse_size(a.window_size, wo.width, wo.height, "--window-size");
    win = std::make_unique<render::LiveWindow>(wo);
  }
  std::unique_ptr<vtuber::HotkeyReader> hotkeys;
  if (hotkey_cfg) {
    vtuber::HotkeyConfig cfg = std::move(*hotkey_cfg);
    style.check(cfg, a.hotkeys);
    const size_t n = cfg.bindings.size();
    hotkeys = std::make_unique<vtuber::HotkeyReader>(std::move(cfg), [&style](const vtuber::HotkeyAction& act) {
      try {
        spdlog::info("hotkey: {}", style.apply(act));
      } catch (const std::exception& e) {
        spdlog::warn("hotkey: {}", e.what());
      }
    });
    spdlog::info("live: {} hotkey bindings from {} (devices are picked up when plugged in)", n, a.hotkeys);
  }
  p.start();  // warm-up windows: the playout delay's floor is measured before speech arrives
  spdlog::info("live: {} -> window {} frames (context {}, lookahead {}), playout delay {:.0f} ms, smoothing {}",
               source->name(), o.live.window, o.live.context, o.live.lookahead, p.stats().playout_delay * 1e3,
               cli::smoothing_label(p.stats()));

  std::signal(SIGINT, on_sigint);
  std::atomic<bool> capture_done{false};
  std::mutex done_mu;
  std::condition_variable done_cv;  // wakes the main thread the moment the speech ends
  std::string capture_error;
  std::thread capture([&] {
    try {
      AudioChunk c;
      bool warned = false;
      while (!g_stop.load() && source->read(c)) {
        if (!p.feed_audio(c.samples.data(), c.samples.size(), kAudioRate, c.capture_time) && !warned) {
          warned = true;  // said once, when it starts; the total is in the summary and --stats-json
          spdlog::warn("live: audio arrives faster than real time: the {:.0f} s input ring is full and samples are "
                       "being dropped (for a file, use --audio F --realtime, --stdin RATE --realtime, or `motus render`)",
                       static_cast<double>(p.stats().input_capacity) / kAudioRate);
        }
      }
    } catch (const std::exception& e) {
      capture_error = e.what();
    }
    {
      std::lock_guard<std::mutex> lock(done_mu);
      capture_done.store(true);
    }
    done_cv.notify_all();
  });

  if (win) {
    const auto& emotions = model->config().emotions;
    std::optional<Retargeter> window_retarget;  // its own solver: the window shows a subset of frames
    if (avatar) window_retarget.emplace(avatar_skel);
    TimedPose tp;
    bool have = false, fresh = true;
    Pose drawn;  // what the window shows: the newest pose, retargeted once when an avatar is given
    FaceWeights face;
    while (!capture_done.load() && !win->should_close() && !g_stop.load()) {
      TimedPose next;
      if (p.wait_pose(next, 1.0 / 60)) {
        tp = std::move(next);
        have = fresh = true;
        while (p.poll_pose(next)) tp = std::move(next);  // show the newest
      }
      const PipelineStats st = p.stats();
      render::LiveStats ls;
      ls.latency_ms = st.latency.p50_ms;
      ls.misses = st.deadline_misses;
      const int emotion = style.emotion();
      ls.emotion = emotion < static_cast<int>(emotions.size()) ? emotions[emotion] : "";
      if (fresh) {
        const Pose& shown = have ? tp.pose : p.idle_pose();
        drawn = window_retarget ? render::canonical_pose_for(avatar_skel, window_retarget->solve(shown)) : shown;
        face = have ? tp.face : FaceWeights{};
        fresh = false;
      }
      win->show(drawn, ls, face);
      if (stats_log) stats_log->maybe_write(p, now_seconds());
      for (const auto& k : win->poll_keys()) {
        if (k.kind == render::LiveKey::kQuit) g_stop.store(true);
        if (k.kind == render::LiveKey::kEmotion && k.emotion < static_cast<int>(emotions.size()))
          style.set_emotion(k.emotion);
      }
    }
    g_stop.store(true);
  }
  // Without a window the main thread only keeps the periodic log until the speech ends, and
  // must notice the end at once: finish() declares it to the scheduler, and the last window
  // cannot run before that (a 250 ms poll here cost the last window its deadline in a soak).
  while (stats_log && !capture_done.load()) {
    stats_log->maybe_write(p, now_seconds());
    std::unique_lock<std::mutex> lock(done_mu);
    done_cv.wait_for(lock, std::chrono::milliseconds(250), [&] { return capture_done.load(); });
  }
  capture.join();
  p.finish();
  hotkeys.reset();
  if (!capture_error.empty()) throw InputError(source->name(), capture_error);
  if (const std::string e = p.error(); !e.empty()) throw RuntimeError("the live stream stopped: " + e);

  PipelineStats st = p.stats();
  if (st.retrieval != "off")
    spdlog::info("live: retrieval {} (strength {:g}): {} windows, {:.2f} ms thread CPU per window (budget 2 ms)",
                 st.retrieval, st.retrieval_strength, st.retrieval_windows, st.retrieval_cpu_ms_per_window);
  spdlog::info("live: {} frames, {} windows, latency p50 {:.0f} / p95 {:.0f} / max {:.0f} ms, {} deadline misses",
               st.frames, st.windows, st.latency.p50_ms, st.latency.p95_ms, st.latency.max_ms, st.deadline_misses);
  spdlog::info("live: model {:.0f} ms per window (p95 {:.0f}, max {:.0f}; a window every {:.0f} ms), closest to a deadline {:.0f} ms, playout delay {:.0f} -> {:.0f} ms (max {:.0f})",
               st.window_ms.p50_ms, st.window_ms.p95_ms, st.window_ms.max_ms, st.window_budget * 1e3, st.window_slack_min * 1e3,
               st.playout_initial * 1e3, st.playout_delay * 1e3, st.playout_max * 1e3);
  if (vmc) {
    vmc->close();
    const vtuber::VmcStats vs = vmc->stats();
    spdlog::info("live: VMC {} frames in {} datagrams ({} send errors, {} merged, {} dropped), capture -> sent p50 {:.1f} / p95 {:.1f} / max {:.1f} ms (published -> sent p50 {:.2f} / p95 {:.2f} ms)",
                 vs.frames_sent, vs.datagrams_sent, vs.send_errors, vs.skipped, vs.dropped, vs.latency.p50_ms,
                 vs.latency.p95_ms, vs.latency.max_ms, vs.hop.p50_ms, vs.hop.p95_ms);
    // The lips' own path: what a viewer sees of the voice (ITU-R BT.1359: 90 ms is the limit).
    spdlog::info("live: VMC mouth: speech captured -> its Blend/Apply sent p50 {:.1f} / p95 {:.1f} / max {:.1f} ms",
                 vs.mouth.p50_ms, vs.mouth.p95_ms, vs.mouth.max_ms);
    st.mouth_sent_latency = vs.mouth;
    // UDP cannot confirm delivery; a closed port on the receiver's host answers "unreachable".
    if (vs.refused > 0)
      spdlog::warn("live: VMC: nothing is listening on {}:{} ({} datagrams refused): is the receiver running, "
                   "with VMC receiving enabled on that port?",
                   vmc->options().host, vmc->options().port, vs.refused);
  }
  if (offscreen) {
    const cli::OffscreenStats os = offscreen->finish();
    spdlog::info("live: rendered {} frames offscreen ({} poses skipped while behind), draw+read p50 {:.1f} / p95 {:.1f} / max {:.1f} ms",
                 os.frames_drawn, os.poses_skipped, os.draw.p50_ms, os.draw.p95_ms, os.draw.max_ms);
  }
  if (st.audio_dropped > 0) spdlog::warn("live: {} audio samples dropped (input ring full)", st.audio_dropped);
  if (!a.stats_json.empty()) cli::write_stats_json(st, a.stats_json);
  if (stats_log) stats_log->write_final(p, now_seconds());
  if (!a.out_bvh.empty()) {
    clip.clip.meta.source = "generated";
    write_bvh(clip.clip, a.out_bvh);
    std::printf("wrote %s (%d frames)\n", a.out_bvh.c_str(), clip.clip.frames());
  }
  return 0;
}

motus::cli::Command live_cmd("live", [](CLI::App& app) {
  auto a = std::make_shared<LiveArgs>();
  app.description("Live speech -> gestures at 30 Hz (mic, stdin, or a file replayed in real time)");
  app.add_option("--audio", a->audio, "Speech file to replay (needs --realtime)");
  app.add_flag("--realtime", a->realtime,
               "Replay --audio (or --stdin) at wall-clock speed, as if captured live (a file on stdin always is)");
  app.add_option("--mic", a->mic, "Microphone (default device, index, or name substring)")->expected(0, 1)->default_str("default");
  app.add_option("--stdin", a->stdin_rate, "Raw mono PCM on stdin at RATE Hz (see --format)");
  app.add_option("--format", a->format, "stdin PCM format: s16le or f32le")->capture_default_str();
  app.add_option("--out-bvh", a->out_bvh, "Write the published motion as BVH at the end");
  app.add_option("--stats-json", a->stats_json, "Write latency and deadline misses as JSON at the end");
  app.add_option("--stats-log", a->stats_log,
                 "Append one JSON line every --stats-every seconds: that interval's latency, counters, memory");
  app.add_option("--stats-every", a->stats_every, "Seconds between --stats-log lines")->capture_default_str();
  app.add_flag("--window", a->window, "Show the avatar in a window (keys 1-9,0: emotion; Esc: quit)");
  app.add_option("--window-size", a->window_size, "The window's size, WxH (default 960x540)");
  app.add_option("--avatar", a->avatar, "VRM/glTF avatar: shown by --window, and --vmc sends the motion retargeted onto it");
  app.add_option("--hotkeys", a->hotkeys, "JSON file binding Stream Deck keys / gamepad buttons to emotion, identity, guidance");
  app.add_option("--render-offscreen", a->offscreen_size, "Also draw every pose headless (OSMesa) at WxH, e.g. 1280x720")
      ->expected(0, 1)
      ->default_str("1280x720");
  app.add_option("--frames-dir", a->offscreen_frames, "With --render-offscreen: write the drawn frames as PNGs here");
  app.add_option("--vmc", a->vmc, "Send VMC protocol to HOST:PORT (e.g. 127.0.0.1:39539)");
  app.add_option("--vmc-rate", a->vmc_rate, "Most VMC frames per second, 1..240 (the motion is 30 Hz; lower merges frames)")
      ->capture_default_str();
  app.add_option("--vmc-blend", a->vmc_blend,
                 "Expressions over VMC (/VMC/Ext/Blend/Val + Apply: lip sync, blink, emotion): vrm0 names "
                 "(A, I, U, E, O, Blink, Joy, ...), vrm1 names (aa, ih, ..., happy) or off")
      ->check(CLI::IsMember({"vrm0", "vrm1", "off"}))
      ->capture_default_str();
  app.add_flag("--vmc-unbundled", a->vmc_unbundled, "Send each VMC message as its own datagram (receivers that cannot read OSC bundles)");
  app.add_option("--live-window", a->live.window, "Frames per model window")->capture_default_str();
  app.add_option("--context", a->live.context, "Frames clamped to the previous output")->capture_default_str();
  app.add_option("--lookahead", a->live.lookahead, "Frames of speech heard ahead, not published")->capture_default_str();
  app.add_option("--blend", a->live.blend, "Cross-fade frames into each window (<= lookahead)")->capture_default_str();
  app.add_option("--playout-delay", a->live.playout_delay, "Seconds the motion trails capture (0 = measured at start, raised when the model is late)");
  motus::cli::add_style_options(app, a->style);
  return [a]() { return run_live(*a); };
});

}  // namespace
