#include "runtime/complete/completion.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include <glm/gtc/quaternion.hpp>

#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/motion/representation.h"
#include "runtime/motion/skeleton.h"

namespace motus {

bool part_has_channels(Part p) { return rep_layout().parts[static_cast<int>(p)].size() > 0; }

PartMask missing_parts(const MotionClip& clip) {
  PartMask missing{};
  const Skeleton& sk = canonical_skeleton();
  for (int p = 0; p < kPartCount; ++p) {
    if (!part_has_channels(static_cast<Part>(p))) continue;
    if (!clip.parts[p]) {
      missing[p] = true;
      continue;
    }
    if (static_cast<Part>(p) == Part::Root || clip.frames() == 0) continue;  // a still root is still data
    bool at_rest = true;
    for (int b : sk.bones_of(static_cast<Part>(p)))
      for (int f = 0; f < clip.frames() && at_rest; ++f) {
        const glm::quat& q = clip.rot(f, b);
        at_rest = q.w == 1.0f && q.x == 0.0f && q.y == 0.0f && q.z == 0.0f;
      }
    missing[p] = at_rest;
  }
  return missing;
}

namespace {

// Per model part index, the runtime Part it is (the file names its parts; they are matched by
// name so a file with another order still lines up).
std::vector<int> model_parts(const ModelConfig& c) {
  std::vector<int> out;
  for (const std::string& name : c.part_names) {
    const auto p = part_from_name(name);
    if (!p) throw InputError("model", "unknown body part '" + name + "' in the model file");
    out.push_back(static_cast<int>(*p));
  }
  return out;
}

// Zero-phase Gaussian low-pass of the entries window [s, e) just generated, over themselves and
// the fixed entries around them (frames past the window are not there yet): a fixed entry never
// moves and a fresh one next to it is averaged with it.
void smooth_fresh(std::vector<float>& rep, const std::vector<uint8_t>& fixed, const std::vector<int>& column_part, int s,
                  int e, int T, int D, int P, double hz, double fps) {
  if (hz <= 0) return;
  // A Gaussian's -3 dB point is 0.1325 / sigma (seconds).
  const double sigma = 0.1325 / hz * fps;
  const int r = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  std::vector<double> w(2 * r + 1);
  for (int i = -r; i <= r; ++i) w[i + r] = std::exp(-0.5 * i * i / (sigma * sigma));
  auto is_fixed = [&](int f, int j) { return fixed[static_cast<size_t>(f) * P + column_part[j]] != 0; };
  const int lo = std::max(0, s - r), hi = std::min(T, e + r);
  const std::vector<float> src(rep.begin() + static_cast<size_t>(lo) * D, rep.begin() + static_cast<size_t>(hi) * D);
  for (int f = s; f < e; ++f)
    for (int j = 0; j < D; ++j) {
      if (is_fixed(f, j)) continue;
      double acc = 0, ws = 0;
      for (int i = -r; i <= r; ++i) {
        const int g = f + i;
        if (g < 0 || g >= T || ((g < s || g >= e) && !is_fixed(g, j))) continue;
        acc += w[i + r] * src[static_cast<size_t>(g - lo) * D + j];
        ws += w[i + r];
      }
      rep[static_cast<size_t>(f) * D + j] = static_cast<float>(acc / ws);
    }
}

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

// A generated root is decoded by integrating generated velocities, so over a gap it starts from
// wherever the decode had drifted to and ends away from the kept root after the gap. Each gap is
// re-anchored rigidly (about +Y) at the kept frame before it, and the error left at the kept frame
// after it is spread over the gap (smoothstep), so the root joins the kept motion at both ends.
// `out` holds the decoded clip; frames whose root is kept are set to the input's here.
void rejoin_root(MotionClip& out, const MotionClip& in, const std::vector<bool>& root_gen) {
  const int T = out.frames();
  const MotionClip dec = out;
  for (int f = 0; f < T && f < in.frames(); ++f)
    if (!root_gen[f]) {
      out.root_positions[f] = in.root_positions[f];
      out.rot(f, 0) = in.rot(f, 0);
    }
  const glm::vec3 up(0, 1, 0);
  int f = 0;
  while (f < T) {
    if (!root_gen[f]) {
      ++f;
      continue;
    }
    const int a = f;
    while (f < T && root_gen[f]) ++f;
    const int b = f;  // first kept root frame after the gap, or T
    if (a > 0) {
      const float yaw = std::remainder(heading_yaw(in.rot(a - 1, 0)) - heading_yaw(dec.rot(a - 1, 0)), 2.0f * static_cast<float>(M_PI));
      const glm::quat R = glm::angleAxis(yaw, up);
      for (int g = a; g < b; ++g) {
        out.root_positions[g] = in.root_positions[a - 1] + R * (dec.root_positions[g] - dec.root_positions[a - 1]);
        out.rot(g, 0) = R * dec.rot(g, 0);
      }
      if (b < T) {  // where the re-anchored decode would put the kept frame after the gap
        const glm::vec3 pb = in.root_positions[a - 1] + R * (dec.root_positions[b] - dec.root_positions[a - 1]);
        const glm::quat qb = R * dec.rot(b, 0);
        const glm::vec3 dp = pb - in.root_positions[b];
        const float dyaw = std::remainder(heading_yaw(qb) - heading_yaw(in.rot(b, 0)), 2.0f * static_cast<float>(M_PI));
        for (int g = a; g < b; ++g) {
          const float w = static_cast<float>(smoothstep(static_cast<double>(g - a + 1) / (b - a + 1)));
          out.root_positions[g] -= dp * w;
          out.rot(g, 0) = glm::angleAxis(-dyaw * w, up) * out.rot(g, 0);
        }
      }
    } else if (b < T) {
      const glm::vec3 dp = dec.root_positions[b] - in.root_positions[b];
      const float dyaw = std::remainder(heading_yaw(dec.rot(b, 0)) - heading_yaw(in.rot(b, 0)), 2.0f * static_cast<float>(M_PI));
      for (int g = a; g < b; ++g) {
        const float w = static_cast<float>(smoothstep(static_cast<double>(g - a + 1) / (b - a + 1)));
        out.root_positions[g] -= dp * w;
        out.rot(g, 0) = glm::angleAxis(-dyaw * w, up) * out.rot(g, 0);
      }
    }
  }
}

// The sampler keeps the known entries exactly, but the entries it generates next to them start
// from where the model's own motion is, not where the kept motion is: on the shipped model the
// first generated frame of a span steps ~15x the clip's frame-to-frame change (measured on the
// held-out BEAT2 take). Each run of newly generated frames of a column is corrected so that it
// leaves the fixed frame before it with that frame's position and velocity and arrives at the
// fixed frame after it the same way (a Hermite-style offset: position error plus velocity error
// times the distance from the seam); the corrections fade across the run with a smoothstep, over
// at most kOpenFade frames where only one side is fixed (prediction, a chain of windows).
constexpr int kOpenFade = 15;
constexpr double kVelocityReach = 3.0;  // frames

void join_seams(std::vector<float>& rep, const std::vector<uint8_t>& fixed, const std::vector<int>& column_part, int s, int e,
                int T, int D, int P) {
  auto is_fixed = [&](int f, int j) { return f >= 0 && f < T && fixed[static_cast<size_t>(f) * P + column_part[j]] != 0; };
  auto at = [&](int f, int j) -> float& { return rep[static_cast<size_t>(f) * D + j]; };
  for (int j = 0; j < D; ++j) {
    int f = s;
    while (f < e) {
      if (is_fixed(f, j)) {
        ++f;
        continue;
      }
      const int a = f;
      while (f < e && !is_fixed(f, j)) ++f;
      const int b = f, n = b - a;
      const bool left = is_fixed(a - 1, j), right = b < e && is_fixed(b, j);
      // Position and velocity errors against the kept motion on each side. The root's velocity
      // columns are matched in value only: a slope on a velocity would integrate into drift.
      const bool rate = j < 3;
      double dl = 0, dvl = 0, dr = 0, dvr = 0;
      if (left) {
        const double v = is_fixed(a - 2, j) ? at(a - 1, j) - at(a - 2, j) : 0.0;
        dl = at(a, j) - (at(a - 1, j) + v);
        dvl = rate ? 0.0 : (n > 1 ? at(a + 1, j) - at(a, j) : v) - v;
      }
      if (right) {
        const double v = is_fixed(b + 1, j) ? at(b + 1, j) - at(b, j) : 0.0;
        dr = at(b - 1, j) - (at(b, j) - v);
        dvr = rate ? 0.0 : (n > 1 ? at(b - 1, j) - at(b - 2, j) : v) - v;
      }
      for (int g = a; g < b; ++g) {
        double wl = 0, wr = 0;
        if (left && right) {
          const double u = static_cast<double>(g - a + 1) / (n + 1);
          wl = 1 - smoothstep(u);
          wr = smoothstep(u);
        } else if (left) {
          wl = 1 - smoothstep(static_cast<double>(g - a) / std::min(n, kOpenFade));
        } else if (right) {
          wr = 1 - smoothstep(static_cast<double>(b - 1 - g) / std::min(n, kOpenFade));
        }
        // The velocity terms reach only a few frames (kVelocityReach): enough for the seam, not so
        // far that a mismatch in the model's speed bends the middle of the span.
        const double ul = g - a, ur = b - 1 - g;
        at(g, j) -= static_cast<float>(wl * (dl + dvl * ul * std::exp(-ul / kVelocityReach)) +
                                       wr * (dr - dvr * ur * std::exp(-ur / kVelocityReach)));
      }
    }
  }
}

}  // namespace

MotionClip complete_motion(const Model& model, ThreadPool& pool, const MotionClip& clip, const std::vector<PartMask>& keep,
                           const float* features, const CompletionOptions& o, CompletionStats* stats) {
  const ModelConfig& c = model.config();
  const int D = c.rep_dim, P = c.n_parts(), A = c.audio_dim;
  const int Tin = clip.frames(), T = static_cast<int>(keep.size());
  if (D != kRepDim) throw InputError("model", "motion representation has " + std::to_string(D) + " columns, expected " + std::to_string(kRepDim));
  if (std::abs(clip.fps - c.fps) > 1e-6) throw InputError("completion", "clip must be at the model's " + std::to_string(c.fps) + " fps");
  if (Tin < 1) throw InputError("completion", "the clip has no frames");
  if (T < Tin) throw InputError("completion", "the mask is shorter than the clip");
  if (o.window < 2 || o.context < 0 || o.context >= o.window)
    throw InputError("completion", "window " + std::to_string(o.window) + " / context " + std::to_string(o.context) + " is not a plan");
  const std::vector<int> part_of = model_parts(c);

  // Fixed flags per frame and model part (1 = known); frames past the input are always generated.
  std::vector<uint8_t> fixed(static_cast<size_t>(T) * P, 0);
  int64_t to_generate = 0;
  for (int f = 0; f < T; ++f) {
    bool any = false;
    for (int q = 0; q < P; ++q) {
      const bool has_cols = part_has_channels(static_cast<Part>(part_of[q]));
      // A part without channels is "known" everywhere: there is nothing of it to generate.
      const bool k = !has_cols || (f < Tin && keep[f][part_of[q]]);
      fixed[static_cast<size_t>(f) * P + q] = k ? 1 : 0;
      any |= !k;
    }
    to_generate += any;
  }
  if (to_generate == 0) throw InputError("completion", "nothing to generate: every frame and part is kept");

  std::vector<float> rep(static_cast<size_t>(T) * D, 0.0f);
  {
    const std::vector<float> in_rep = encode(clip);
    std::copy(in_rep.begin(), in_rep.end(), rep.begin());
  }
  const std::vector<float> silence(static_cast<size_t>(o.window) * A, 0.0f);
  Generator generator(model, pool, GeneratorOptions{1, o.window});
  std::vector<float> out(static_cast<size_t>(o.window) * D);
  auto frame_open = [&](int f) {
    for (int q = 0; q < P; ++q)
      if (!fixed[static_cast<size_t>(f) * P + q]) return true;
    return false;
  };
  int windows = 0;
  double seconds = 0;
  int f0 = 0;
  for (;;) {
    while (f0 < T && !frame_open(f0)) ++f0;
    if (f0 >= T) break;
    const int s = std::max(0, f0 - o.context);
    const int e = std::min(T, s + o.window);
    const int W = e - s;
    WindowRequest r;
    r.frames = W;
    r.speech = features != nullptr;
    r.features = features ? features + static_cast<size_t>(s) * A : silence.data();
    r.emotion = o.emotion;
    r.identity = o.identity;
    // Each window its own noise, a function of the seed and where it starts only.
    r.seed = o.seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(s);
    r.known = rep.data() + static_cast<size_t>(s) * D;
    r.known_parts = fixed.data() + static_cast<size_t>(s) * P;
    float* dst = out.data();
    const auto t0 = std::chrono::steady_clock::now();
    generator.generate_into(std::span<const WindowRequest>(&r, 1), o.sampler, std::span<float* const>(&dst, 1));
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++windows;
    for (int f = s; f < e; ++f)
      for (int j = 0; j < D; ++j)
        if (!fixed[static_cast<size_t>(f) * P + c.column_part[j]]) rep[static_cast<size_t>(f) * D + j] = out[static_cast<size_t>(f - s) * D + j];
    smooth_fresh(rep, fixed, c.column_part, s, e, T, D, P, o.smooth_hz, c.fps);
    join_seams(rep, fixed, c.column_part, s, e, T, D, P);
    // Everything this window generated is now fixed: the next window continues from it.
    for (int f = s; f < e; ++f)
      for (int q = 0; q < P; ++q) fixed[static_cast<size_t>(f) * P + q] = 1;
    f0 = e;
    if (o.progress) o.progress(e, T);
  }

  MotionClip result = decode(rep, T, clip.fps, root_start(clip));
  result.meta = clip.meta;
  result.parts = kAllParts;
  // Kept parts come out as the input had them, bit for bit (decode(encode(x)) rounds).
  const Skeleton& sk = canonical_skeleton();
  std::vector<bool> root_gen(static_cast<size_t>(T), false);
  for (int f = 0; f < T; ++f) {
    for (int q = 0; q < P; ++q) {
      const Part part = static_cast<Part>(part_of[q]);
      const bool kept = f < Tin && keep[f][part_of[q]] && part_has_channels(part);
      if (part == Part::Root) root_gen[f] = !kept;
      if (!kept) continue;
      if (part == Part::Root) continue;  // rejoin_root() sets the kept root
      for (int b : sk.bones_of(part)) result.rot(f, b) = clip.rot(f, b);
    }
  }
  rejoin_root(result, clip, root_gen);
  if (stats) {
    stats->windows = windows;
    stats->generated = to_generate;
    stats->model_seconds = seconds;
  }
  return result;
}

}  // namespace motus
