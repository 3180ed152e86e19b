#include "runtime/retrieval/genea_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "runtime/error.h"

namespace motus {

namespace {

// Mean over every (frame, joint) of |n-th difference| * fps^n.
double mean_difference_norm(const JointPositions& p, int order, double fps) {
  if (p.frames <= order) return 0.0;
  static constexpr int kBinomial[4][4] = {{1, 0, 0, 0}, {1, -1, 0, 0}, {1, -2, 1, 0}, {1, -3, 3, -1}};
  const int J = p.joints;
  double sum = 0.0;
  for (int t = order; t < p.frames; ++t)
    for (int j = 0; j < J; ++j) {
      double d[3] = {0, 0, 0};
      for (int k = 0; k <= order; ++k) {
        const float* x = p.data + (static_cast<size_t>(t - k) * J + j) * 3;
        for (int c = 0; c < 3; ++c) d[c] += kBinomial[order][k] * static_cast<double>(x[c]);
      }
      sum += std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    }
  return sum / (static_cast<double>(p.frames - order) * J) * std::pow(fps, order);
}

// In float32, as numpy computes them on the float32 positions: a speed that sits on a histogram
// edge then falls into the same bin on both sides.
std::vector<double> joint_speeds(const JointPositions& p, int j, double fps) {
  std::vector<double> v(p.frames - 1);
  const float f = static_cast<float>(fps);
  for (int t = 1; t < p.frames; ++t) {
    const float* a = p.data + (static_cast<size_t>(t) * p.joints + j) * 3;
    const float* b = p.data + (static_cast<size_t>(t - 1) * p.joints + j) * 3;
    const float dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    v[t - 1] = std::sqrt(dx * dx + dy * dy + dz * dz) * f;
  }
  return v;
}

// numpy.percentile's default (linear interpolation between closest ranks).
double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q / 100.0 * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - lo);
}

}  // namespace

double mean_acceleration(const JointPositions& p, double fps) { return mean_difference_norm(p, 2, fps); }
double mean_jerk(const JointPositions& p, double fps) { return mean_difference_norm(p, 3, fps); }

double speed_hellinger(const JointPositions& p, const JointPositions& ref, double fps, int bins) {
  if (p.frames < 2 || ref.frames < 2) return 1.0;
  if (p.joints != ref.joints) throw InputError("speed_hellinger", "motion and capture have different joint counts");
  double total = 0.0;
  for (int j = 0; j < ref.joints; ++j) {
    const std::vector<double> v = joint_speeds(p, j, fps), r = joint_speeds(ref, j, fps);
    const double top = std::max(percentile(r, 99.5), 1e-6);
    // Edges linspace(0, top, bins): bin i holds edge[i] <= x < edge[i+1]; the last takes x >= top.
    auto histogram = [&](const std::vector<double>& x) {
      std::vector<double> h(bins, 0.0);
      const double step = top / (bins - 1);
      for (double s : x) {
        int i = static_cast<int>(std::floor(s / step));
        // The edges are linspace's, not multiples of `step` in floating point: settle the
        // neighbours of an edge against the edge values themselves.
        auto edge = [&](int k) { return k == bins - 1 ? top : k * step; };
        i = std::clamp(i, 0, bins - 1);
        while (i > 0 && s < edge(i)) --i;
        while (i < bins - 1 && s >= edge(i + 1)) ++i;
        h[i] += 1.0;
      }
      for (double& c : h) c /= static_cast<double>(x.size());
      return h;
    };
    const std::vector<double> hp = histogram(v), hr = histogram(r);
    double bc = 0.0;
    for (int i = 0; i < bins; ++i) bc += std::sqrt(hp[i] * hr[i]);
    total += std::sqrt(std::max(0.0, 1.0 - bc));
  }
  return total / ref.joints;
}

double speed_follow(const JointPositions& p, const JointPositions& ref, double fps, double window_s) {
  if (p.joints != ref.joints) throw InputError("speed_follow", "motion and capture have different joint counts");
  const int w = std::max(1, static_cast<int>(std::lround(window_s * fps)));
  const int n = (std::min(p.frames, ref.frames) - 1) / w;
  if (n < 3) return std::numeric_limits<double>::quiet_NaN();
  // Per window the mean over its frames and every joint of the joint speed (metrics.joint_speed).
  auto windows = [&](const JointPositions& x) {
    std::vector<double> m(n, 0.0);
    for (int j = 0; j < x.joints; ++j) {
      const std::vector<double> v = joint_speeds(x, j, fps);
      for (int k = 0; k < n; ++k)
        for (int t = k * w; t < (k + 1) * w; ++t) m[k] += v[t];
    }
    for (double& s : m) s /= static_cast<double>(w) * x.joints;
    return m;
  };
  const std::vector<double> a = windows(p), b = windows(ref);
  double ma = 0.0, mb = 0.0;
  for (int k = 0; k < n; ++k) ma += a[k] / n, mb += b[k] / n;
  double ab = 0.0, aa = 0.0, bb = 0.0;
  for (int k = 0; k < n; ++k) ab += (a[k] - ma) * (b[k] - mb), aa += (a[k] - ma) * (a[k] - ma), bb += (b[k] - mb) * (b[k] - mb);
  // The Python side's constant test is on the standard deviation: 1e-9 of it is 1e-18 n here.
  if (aa < 1e-18 * n || bb < 1e-18 * n) return 0.0;
  return ab / std::sqrt(aa * bb);
}

GeneaProxies genea_proxies(const JointPositions& p, const JointPositions& ref, double fps) {
  GeneaProxies g;
  g.acc_ratio = mean_acceleration(p, fps) / std::max(mean_acceleration(ref, fps), 1e-9);
  g.jerk_ratio = mean_jerk(p, fps) / std::max(mean_jerk(ref, fps), 1e-9);
  g.speed_hellinger = speed_hellinger(p, ref, fps);
  g.speed_follow = speed_follow(p, ref, fps);
  return g;
}

}  // namespace motus
