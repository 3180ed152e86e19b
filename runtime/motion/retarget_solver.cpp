#include "runtime/motion/retarget_solver.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <array>
#include <cmath>
#include <optional>

#include "runtime/error.h"
#include "runtime/motion/fk.h"

namespace motus {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Shortest rotation taking unit vector a onto unit vector b.
glm::quat rotation_between(glm::vec3 a, glm::vec3 b) {
  a = glm::normalize(a);
  b = glm::normalize(b);
  const float d = glm::dot(a, b);
  if (d < -0.999999f) {
    glm::vec3 axis = glm::cross(glm::vec3(1, 0, 0), a);
    if (glm::length(axis) < 1e-6f) axis = glm::cross(glm::vec3(0, 1, 0), a);
    return glm::angleAxis(static_cast<float>(kPi), glm::normalize(axis));
  }
  const glm::vec3 c = glm::cross(a, b);
  return glm::normalize(glm::quat(1.0f + d, c.x, c.y, c.z));
}

using Q = std::array<double, 4>;  // Ceres order: w, x, y, z
using V = std::array<double, 3>;
Q to_q(const glm::quat& q) { return {q.w, q.x, q.y, q.z}; }
V to_v(const glm::vec3& v) { return {v.x, v.y, v.z}; }

// One arm: shoulder, upper arm, lower arm, hand; each refined by a rotation vector applied on
// the right of its direction-copy local rotation.
struct ArmCost {
  static constexpr int kResiduals = 4 * 3 + 3 + 4 * 3 + 4 * 4 + 4;
  Q chest;                       // chest world rotation (fixed this frame)
  std::array<Q, 4> init, prev, rest_inv;
  std::array<double, 4> limit_cos;  // cos(half the joint-limit angle), relative to rest
  V shoulder_offset;             // shoulder position in the chest frame
  std::array<V, 4> child;        // each bone's direction child offset, in its own frame
  std::array<V, 4> target_dir;   // unit world directions
  std::array<double, 4> dir_weight;
  V target_hand;                 // hand position relative to the chest, world
  double w_hand, w_prior, w_smooth, w_limit;

  template <class T>
  bool operator()(const T* const d0, const T* const d1, const T* const d2, const T* const d3, T* r) const {
    const T* d[4] = {d0, d1, d2, d3};
    T global[5][4];
    for (int k = 0; k < 4; ++k) global[0][k] = T(chest[k]);
    T local[4][4];
    for (int b = 0; b < 4; ++b) {
      T qd[4], l0[4];
      ceres::AngleAxisToQuaternion(d[b], qd);
      for (int k = 0; k < 4; ++k) l0[k] = T(init[b][k]);
      ceres::QuaternionProduct(l0, qd, local[b]);
      ceres::QuaternionProduct(global[b], local[b], global[b + 1]);
    }
    int i = 0;
    // Segment directions.
    for (int b = 0; b < 4; ++b) {
      const double len = std::sqrt(child[b][0] * child[b][0] + child[b][1] * child[b][1] + child[b][2] * child[b][2]);
      T c[3] = {T(child[b][0] / len), T(child[b][1] / len), T(child[b][2] / len)}, out[3];
      ceres::UnitQuaternionRotatePoint(global[b + 1], c, out);
      for (int k = 0; k < 3; ++k) r[i++] = T(dir_weight[b]) * (out[k] - T(target_dir[b][k]));
    }
    // Hand relative to the chest: the chain of offsets, each in its parent's posed frame.
    T p[3], step[3];
    {
      T so[3] = {T(shoulder_offset[0]), T(shoulder_offset[1]), T(shoulder_offset[2])};
      ceres::UnitQuaternionRotatePoint(global[0], so, p);
    }
    for (int b = 0; b < 3; ++b) {
      T c[3] = {T(child[b][0]), T(child[b][1]), T(child[b][2])};
      ceres::UnitQuaternionRotatePoint(global[b + 1], c, step);
      for (int k = 0; k < 3; ++k) p[k] += step[k];
    }
    for (int k = 0; k < 3; ++k) r[i++] = T(w_hand) * (p[k] - T(target_hand[k]));
    // Stay near the direction copy (it carries the source's twist).
    for (int b = 0; b < 4; ++b)
      for (int k = 0; k < 3; ++k) r[i++] = T(w_prior) * d[b][k];
    // Temporal smoothness against the previous frame's solution.
    for (int b = 0; b < 4; ++b)
      for (int k = 0; k < 4; ++k) r[i++] = T(w_smooth) * (local[b][k] - T(prev[b][k]));
    // Joint limits: the rotation away from rest may not exceed its angle.
    for (int b = 0; b < 4; ++b) {
      T ri[4], rel[4];
      for (int k = 0; k < 4; ++k) ri[k] = T(rest_inv[b][k]);
      ceres::QuaternionProduct(ri, local[b], rel);
      const T aw = rel[0] < T(0) ? -rel[0] : rel[0];
      const T v = T(limit_cos[b]) - aw;
      r[i++] = v > T(0) ? T(w_limit) * v : T(0);
    }
    return true;
  }
};

struct Arm {
  int chest = -1;
  std::array<int, 4> bones{-1, -1, -1, -1};  // avatar: shoulder, upper, lower, hand
  int finger = -1;                           // avatar hand's direction child (middle proximal)
  int canon_chest = -1, canon_hand = -1;
  double scale = 1.0;
};

}  // namespace

struct Retargeter::Impl {
  RetargetSkeleton avatar;
  RetargetOptions options;
  std::vector<int> canon_of;        // avatar bone -> canonical bone, -1 unmapped
  std::vector<int> dir_child;       // avatar bone -> avatar child used for its direction, -1 none
  std::vector<glm::quat> rest_global;
  std::vector<glm::quat> align;     // rotation_between(avatar rest dir, canonical rest dir)
  double root_scale = 1.0;
  std::array<Arm, 2> arms;          // left, right
  std::optional<std::vector<glm::quat>> prev;
};

Retargeter::Retargeter(RetargetSkeleton avatar, RetargetOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.avatar = std::move(avatar);
  m.options = options;
  const Skeleton& canon = canonical_skeleton();
  const int n = m.avatar.size();
  for (int i = 0; i < n; ++i) {
    const int p = m.avatar.bones[i].parent;
    if (p >= i || (i > 0 && p < 0) || (i == 0 && p >= 0))
      throw InputError("avatar skeleton", "bone " + m.avatar.bones[i].name + " has a bad parent (parents must come first, one root)");
  }
  if (n == 0 || m.avatar.bones[0].name != "Hips") throw InputError("avatar skeleton", "the root bone must be Hips");
  const auto rest = avatar_fk(m.avatar, {}, nullptr);
  m.canon_of.assign(n, -1);
  m.dir_child.assign(n, -1);
  m.rest_global.resize(n);
  m.align.assign(n, glm::quat(1, 0, 0, 0));
  for (int i = 0; i < n; ++i) {
    m.canon_of[i] = canon.find(m.avatar.bones[i].name);
    m.rest_global[i] = rest[i].rotation;
  }
  // The child that gives a bone its direction: the spine/neck/middle-finger line, else the
  // first mapped child (the same choice on both skeletons, by name).
  for (int i = 0; i < n; ++i) {
    const int j = m.canon_of[i];
    if (j < 0) continue;
    int best = -1, best_rank = 99;
    for (int c = 0; c < n; ++c) {
      if (m.avatar.bones[c].parent != i || m.canon_of[c] < 0 || canon.bones[m.canon_of[c]].parent != j) continue;
      const std::string& nm = m.avatar.bones[c].name;
      const int rank = nm.find("MiddleProximal") != std::string::npos || nm == "Spine" || nm == "Neck" ? 0 : 1;
      if (rank < best_rank) best = c, best_rank = rank;
    }
    if (best < 0 || glm::length(m.avatar.bones[best].rest_translation) < 1e-6f) continue;
    m.dir_child[i] = best;
    const glm::vec3 da = rest[best].position - rest[i].position;
    const glm::vec3 dc = canon.bones[m.canon_of[best]].offset;
    m.align[i] = rotation_between(da, dc);
  }
  const float canon_hips = canon.bones[0].offset.y;
  m.root_scale = canon_hips > 0 && rest[0].position.y > 0 ? rest[0].position.y / canon_hips : 1.0;

  const char* names[2][4] = {{"LeftShoulder", "LeftUpperArm", "LeftLowerArm", "LeftHand"},
                             {"RightShoulder", "RightUpperArm", "RightLowerArm", "RightHand"}};
  const auto canon_rest = forward_kinematics(canon, canon.bones[0].offset, std::vector<glm::quat>(canon.size(), glm::quat(1, 0, 0, 0)).data());
  for (int s = 0; s < 2; ++s) {
    Arm& a = m.arms[s];
    bool ok = true;
    for (int b = 0; b < 4; ++b) {
      a.bones[b] = m.avatar.find(names[s][b]);
      ok &= a.bones[b] >= 0 && (b == 0 || m.avatar.bones[a.bones[b]].parent == a.bones[b - 1]);
    }
    if (!ok) {
      a.bones[0] = -1;  // this arm keeps the direction copy
      continue;
    }
    a.chest = m.avatar.bones[a.bones[0]].parent;
    a.canon_chest = m.canon_of[a.chest];
    a.canon_hand = m.canon_of[a.bones[3]];
    a.finger = m.dir_child[a.bones[3]];
    if (a.canon_chest < 0) {
      a.bones[0] = -1;
      continue;
    }
    const double avatar_len = glm::length(rest[a.bones[3]].position - rest[a.bones[2]].position) +
                              glm::length(rest[a.bones[2]].position - rest[a.bones[1]].position) +
                              glm::length(rest[a.bones[1]].position - rest[a.bones[0]].position) +
                              glm::length(rest[a.bones[0]].position - rest[a.chest].position);
    int cj = a.canon_hand;
    double canon_len = 0;
    while (cj >= 0 && cj != a.canon_chest) {
      const int p = canon.bones[cj].parent;
      if (p >= 0) canon_len += glm::length(canon_rest[cj].position - canon_rest[p].position);
      cj = p;
    }
    a.scale = canon_len > 0 ? avatar_len / canon_len : 1.0;
  }
}

Retargeter::~Retargeter() = default;
Retargeter::Retargeter(Retargeter&&) noexcept = default;
Retargeter& Retargeter::operator=(Retargeter&&) noexcept = default;
const RetargetSkeleton& Retargeter::avatar() const { return impl_->avatar; }
double Retargeter::arm_scale(bool left) const { return impl_->arms[left ? 0 : 1].scale; }
void Retargeter::reset() { impl_->prev.reset(); }

RetargetPose Retargeter::direction_copy(const Pose& pose) const {
  const Impl& m = *impl_;
  const Skeleton& canon = canonical_skeleton();
  if (static_cast<int>(pose.rotations.size()) != canon.size())
    throw InputError("pose", "has " + std::to_string(pose.rotations.size()) + " rotations, expected " + std::to_string(canon.size()));
  const auto cg = forward_kinematics(canon, pose.root_position, pose.rotations.data());
  const int n = m.avatar.size();
  RetargetPose out;
  out.root_position = pose.root_position * static_cast<float>(m.root_scale);
  out.local_rotations.resize(n);
  std::vector<glm::quat> global(n);
  for (int i = 0; i < n; ++i) {
    const int p = m.avatar.bones[i].parent;
    const glm::quat pg = p < 0 ? glm::quat(1, 0, 0, 0) : global[p];
    const int j = m.canon_of[i];
    if (j < 0) {
      out.local_rotations[i] = m.avatar.bones[i].rest_rotation;
      global[i] = pg * out.local_rotations[i];
      continue;
    }
    // World: canonical rotation, after taking the avatar's rest frame onto the canonical rest.
    global[i] = glm::normalize(cg[j].rotation * m.align[i] * m.rest_global[i]);
    out.local_rotations[i] = glm::normalize(glm::inverse(pg) * global[i]);
  }
  return out;
}

RetargetPose Retargeter::solve(const Pose& pose, RetargetFrameStats* stats) {
  Impl& m = *impl_;
  const Skeleton& canon = canonical_skeleton();
  RetargetPose out = direction_copy(pose);
  const auto cg = forward_kinematics(canon, pose.root_position, pose.rotations.data());
  const auto ag = avatar_fk(m.avatar, out.root_position, out.local_rotations.data());
  const RetargetOptions& o = m.options;
  const double limits_deg[4] = {45, 170, 160, 100};

  ceres::Problem problem;
  std::array<std::array<double, 3>, 8> delta{};
  for (auto& d : delta) d = {0, 0, 0};
  std::vector<int> solved;
  for (int s = 0; s < 2; ++s) {
    const Arm& a = m.arms[s];
    if (a.bones[0] < 0) continue;
    auto* cost = new ArmCost;
    cost->chest = to_q(ag[a.chest].rotation);
    for (int b = 0; b < 4; ++b) {
      const int i = a.bones[b];
      const glm::quat l0 = out.local_rotations[i];
      cost->init[b] = to_q(l0);
      glm::quat pv = m.prev ? (*m.prev)[i] : l0;
      if (glm::dot(pv, l0) < 0) pv = -pv;
      cost->prev[b] = to_q(pv);
      cost->rest_inv[b] = to_q(glm::inverse(m.avatar.bones[i].rest_rotation));
      cost->limit_cos[b] = std::cos(limits_deg[b] * kPi / 360.0);
      const int c = b < 3 ? a.bones[b + 1] : a.finger;
      const int canon_b = m.canon_of[i];
      const int canon_c = c >= 0 ? m.canon_of[c] : -1;
      if (c >= 0 && canon_c >= 0) {
        cost->child[b] = to_v(m.avatar.bones[c].rest_translation);
        cost->target_dir[b] = to_v(glm::normalize(cg[canon_b].rotation * canon.bones[canon_c].offset));
        cost->dir_weight[b] = o.w_direction;
      } else {
        cost->child[b] = {1, 0, 0};
        cost->target_dir[b] = {0, 0, 0};
        cost->dir_weight[b] = 0;
      }
    }
    cost->shoulder_offset = to_v(m.avatar.bones[a.bones[0]].rest_translation);
    cost->target_hand = to_v((cg[a.canon_hand].position - cg[a.canon_chest].position) * static_cast<float>(a.scale));
    cost->w_hand = o.w_hand;
    cost->w_prior = o.w_prior;
    cost->w_smooth = m.prev ? o.w_smooth : 0.0;
    cost->w_limit = o.w_limit;
    double* p[4];
    for (int b = 0; b < 4; ++b) {
      p[b] = delta[s * 4 + b].data();
      solved.push_back(a.bones[b]);
    }
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ArmCost, ArmCost::kResiduals, 3, 3, 3, 3>(cost),
                             nullptr, p[0], p[1], p[2], p[3]);
  }
  if (problem.NumResidualBlocks() > 0) {
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = o.max_iterations;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (stats) {
      stats->initial_cost = summary.initial_cost;
      stats->final_cost = summary.final_cost;
      stats->iterations = static_cast<int>(summary.iterations.size());
    }
    for (size_t k = 0; k < solved.size(); ++k) {
      const auto& d = delta[k];
      double qd[4];
      ceres::AngleAxisToQuaternion(d.data(), qd);
      const glm::quat dq(static_cast<float>(qd[0]), static_cast<float>(qd[1]), static_cast<float>(qd[2]), static_cast<float>(qd[3]));
      out.local_rotations[solved[k]] = glm::normalize(out.local_rotations[solved[k]] * dq);
    }
  }
  m.prev = out.local_rotations;
  return out;
}

}  // namespace motus
