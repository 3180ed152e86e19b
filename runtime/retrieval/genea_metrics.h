// The GENEA challenge's numerical human-likeness proxies (Kucherenko et al., "Evaluating gesture
// generation in a large-scale open challenge", TOG 2024), defined exactly as
// training/motus_train/metrics.py defines them, so `motus eval` and the Python evaluation give
// the same numbers on the same motion (tests/python/test_library.py compares them live).
// Positions are frames x joints x 3 (metres, eval_positions), at `fps`.
#pragma once
#include <vector>

namespace motus {

struct JointPositions {
  const float* data = nullptr;  // frames x joints x 3
  int frames = 0, joints = 0;
};

double mean_acceleration(const JointPositions& p, double fps = 30.0);  // m/s^2, 0 under 3 frames
double mean_jerk(const JointPositions& p, double fps = 30.0);          // m/s^3, 0 under 4 frames
// Hellinger distance between the per-joint speed histograms of `p` and the capture `ref`: 32 bins
// from 0 to the capture's 99.5th-percentile speed (the top bin takes everything faster),
// averaged over joints. 1 when either has under 2 frames.
double speed_hellinger(const JointPositions& p, const JointPositions& ref, double fps = 30.0, int bins = 32);

// Whether `p` moves where the capture `ref` moves and rests where it rests, whatever its tempo:
// the Pearson correlation of their mean joint speeds over consecutive 2-s windows. 0 when either
// never changes pace; NaN under three windows.
double speed_follow(const JointPositions& p, const JointPositions& ref, double fps = 30.0, double window_s = 2.0);

struct GeneaProxies {
  double acc_ratio = 0, jerk_ratio = 0, speed_hellinger = 1, speed_follow = 0;
};
// The figures `motus eval` reports per system: its acceleration and jerk over the capture's
// (floored at 1e-9, as eval.py), the speed Hellinger distance and the speed following.
GeneaProxies genea_proxies(const JointPositions& p, const JointPositions& ref, double fps = 30.0);

}  // namespace motus
