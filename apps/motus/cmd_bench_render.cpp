// `motus bench render`: render + readback time per frame at 720p, headless (OSMesa/llvmpipe),
// for the default avatar (baseline), the same avatar subdivided to >= 100k triangles, the video
// setting (MSAA) and any avatars given with --avatar, run side by side in one command on one
// context.
#include "cli.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include <sys/resource.h>
#include <unistd.h>

#include "runtime/error.h"
#include "runtime/render/renderer.h"
#include "runtime/render/video.h"

namespace {

struct Params {
  std::string size = "1280x720";
  int frames = 120;
  int msaa = 4;
  size_t heavy_triangles = 100000;
  std::vector<std::string> avatars;
  std::string json_out;
};

// A moving pose so the camera, skinning and shadow all do their per-frame work.
motus::Pose gesture(int f) {
  motus::Pose p = motus::render::rest_pose();
  const float t = f / 30.0f;
  auto rot = [&](const char* bone, glm::vec3 axis, float deg) {
    p.rotations[motus::bone_index(bone)] = glm::angleAxis(glm::radians(deg), glm::normalize(axis));
  };
  rot("LeftUpperArm", {0, 0, 1}, -65 + 20 * std::sin(t * 2.1f));
  rot("RightUpperArm", {0, 0, 1}, 60 + 25 * std::sin(t * 1.7f));
  rot("LeftLowerArm", {0, 1, 0}, 40 + 30 * std::sin(t * 2.5f));
  rot("RightLowerArm", {0, 1, 0}, -50 - 30 * std::sin(t * 2.9f));
  rot("Head", {0, 1, 0}, 15 * std::sin(t));
  p.root_position.x = 0.05f * std::sin(t * 0.5f);
  return p;
}

double cpu_seconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_utime.tv_sec + ru.ru_stime.tv_sec + 1e-6 * (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

// A talking, blinking face: every frame moves the mouth, so meshes with morph targets are
// re-uploaded each frame as they are while someone speaks.
motus::FaceWeights talking(int f) {
  motus::FaceWeights w;
  w.valid = true;
  const float open = 0.5f + 0.5f * std::sin(f * 0.9f);
  w[motus::FacePreset::A] = open * (f % 3 == 0 ? 1.0f : 0.4f);
  w[motus::FacePreset::O] = open * (f % 3 == 1 ? 0.8f : 0.0f);
  w[motus::FacePreset::Blink] = f % 90 < 5 ? 1.0f : 0.0f;
  return w;
}

struct Timing {
  double mean_ms, median_ms, p95_ms;
  double cpu_ms;  // process CPU time per frame (all llvmpipe threads): less skewed by busy neighbours
  size_t triangles;
};

Timing measure(motus::render::GlContext& ctx, const motus::render::Avatar& avatar, int w, int h, int msaa,
               const Params& p) {
  motus::render::SceneOptions scene;
  scene.msaa = msaa;
  motus::render::Renderer r(ctx, avatar, w, h, scene);
  std::vector<uint8_t> px;
  for (int f = 0; f < 5; ++f) {  // warm-up: shader compilation, first allocation
    r.draw(gesture(f), 1.0 / 30, talking(f));
    r.read_rgba(px);
  }
  std::vector<double> ms;
  const double cpu0 = cpu_seconds();
  for (int f = 0; f < p.frames; ++f) {
    const auto t0 = std::chrono::steady_clock::now();
    r.draw(gesture(f), 1.0 / 30, talking(f));
    r.read_rgba(px);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  Timing t{};
  t.cpu_ms = (cpu_seconds() - cpu0) * 1000.0 / p.frames;
  for (double m : ms) t.mean_ms += m / ms.size();
  std::sort(ms.begin(), ms.end());
  t.median_ms = ms[ms.size() / 2];
  t.p95_ms = ms[std::min(ms.size() - 1, ms.size() * 95 / 100)];
  t.triangles = avatar.triangle_count();
  return t;
}

struct Row {
  std::string name;
  Timing t;
};

int run(const Params& p) {
  int w = 0, h = 0;
  motus::render::parse_size(p.size, w, h);
  if (p.frames < 1) throw motus::InputError("--frames", "must be at least 1");
  auto ctx = motus::render::create_osmesa_context();
  const motus::render::Avatar base = motus::render::make_default_avatar();
  std::vector<std::pair<std::string, motus::render::Avatar>> given;
  for (const std::string& path : p.avatars)
    given.emplace_back(std::filesystem::path(path).filename().string(), motus::render::load_avatar(path));
  const motus::render::Avatar heavy = motus::render::densify_avatar(base, p.heavy_triangles);
  std::vector<Row> rows;
  rows.push_back({"default, no msaa", measure(*ctx, base, w, h, 1, p)});
  rows.push_back({"subdivided default, no msaa", measure(*ctx, heavy, w, h, 1, p)});
  rows.push_back({"default, msaa " + std::to_string(p.msaa) + " (video)", measure(*ctx, base, w, h, p.msaa, p)});
  for (const auto& [name, av] : given) rows.push_back({name + ", no msaa", measure(*ctx, av, w, h, 1, p)});

  const char* threads = std::getenv("LP_NUM_THREADS");
  std::printf("bench render: %dx%d, %d frames each, render + readback (RGBA), one OSMesa context\n", w, h, p.frames);
  std::printf("  GL: %s (%s), LP_NUM_THREADS=%s\n", ctx->gl().renderer.c_str(), ctx->gl().version.c_str(),
              threads ? threads : "default");
  std::printf("  %-34s %9s %9s %9s %9s %9s\n", "avatar", "triangles", "mean ms", "median", "p95", "cpu ms");
  const double baseline = rows[0].t.mean_ms;
  for (size_t i = 0; i < rows.size(); ++i) {
    const Timing& t = rows[i].t;
    std::printf("  %-34s %9zu %9.2f %9.2f %9.2f %9.2f  ", rows[i].name.c_str(), t.triangles, t.mean_ms, t.median_ms,
                t.p95_ms, t.cpu_ms);
    if (i == 0) std::printf("(baseline)\n");
    else std::printf("(%.2fx baseline)\n", t.mean_ms / baseline);
  }
  double load[1] = {0};
  getloadavg(load, 1);
  std::string met, missed;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (i == 1 || i == 2) continue;  // the goal is for real avatars without MSAA
    (rows[i].t.mean_ms <= 10.0 ? met : missed) += (rows[i].name.substr(0, rows[i].name.find(',')) + " ");
  }
  std::printf("  goal <= 10 ms per 720p frame: met by [ %s], missed by [ %s] (load average %.1f on %ld cores)\n",
              met.c_str(), missed.c_str(), load[0], sysconf(_SC_NPROCESSORS_ONLN));
  if (!p.json_out.empty()) {
    nlohmann::json j;
    j["size"] = {w, h};
    j["frames"] = p.frames;
    j["gl_renderer"] = ctx->gl().renderer;
    for (const Row& r : rows)
      j["rows"].push_back({{"name", r.name},       {"triangles", r.t.triangles}, {"mean_ms", r.t.mean_ms},
                           {"median_ms", r.t.median_ms}, {"p95_ms", r.t.p95_ms},  {"cpu_ms", r.t.cpu_ms},
                           {"ratio_to_baseline", r.t.mean_ms / baseline}});
    std::ofstream o(p.json_out);
    if (!o) throw motus::InputError(p.json_out, "cannot write JSON output");
    o << j.dump(2) << "\n";
  }
  return motus::cli::kOk;
}

motus::cli::BenchSubject bench_render("render", [](CLI::App& app) {
  auto p = std::make_shared<Params>();
  app.description("Headless render + readback ms per frame: the default avatar, a 100k-triangle one, MSAA, and given avatars");
  app.add_option("--size", p->size, "Frame size WxH")->capture_default_str();
  app.add_option("--frames", p->frames, "Timed frames per avatar")->capture_default_str();
  app.add_option("--msaa", p->msaa, "Multisamples for the third row (the video setting)")->capture_default_str();
  app.add_option("--heavy-triangles", p->heavy_triangles, "Triangle count of the heavy avatar")->capture_default_str();
  app.add_option("--avatar", p->avatars, "Also measure this avatar (VRM/glTF; repeatable)");
  app.add_option("--json", p->json_out, "Write the figures as JSON");
  return [p]() { return run(*p); };
});

}  // namespace
