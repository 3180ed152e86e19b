// motus_motion_native (not motus_motion: that is the C++ library target): the runtime's motion code for Python (training data import, and the tests that
// check the C++ and Python representations agree). Quaternions cross this boundary scalar-last
// (x, y, z, w), as scipy and the Python side use; arrays are float64 in, float32/64 out.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <map>
#include <optional>

#include "runtime/error.h"
#include "runtime/motion/bvh.h"
#include "runtime/motion/capture_import.h"
#include "runtime/motion/representation.h"
#include "runtime/stream/pose_smoother.h"

namespace py = pybind11;
using namespace motus;

namespace {

using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;
using F32 = py::array_t<float, py::array::c_style | py::array::forcecast>;

MotionClip clip_from_arrays(F64 root, F64 quats, double fps) {
  if (root.ndim() != 2 || root.shape(1) != 3) throw InputError("root", "must be (T,3)");
  const int T = static_cast<int>(root.shape(0));
  if (quats.ndim() != 3 || quats.shape(0) != T || quats.shape(1) != kCanonicalBones || quats.shape(2) != 4)
    throw InputError("quats", "must be (T," + std::to_string(kCanonicalBones) + ",4)");
  MotionClip c;
  c.fps = fps;
  c.resize(T);
  auto r = root.unchecked<2>();
  auto q = quats.unchecked<3>();
  for (int t = 0; t < T; ++t) {
    c.root_positions[t] = glm::vec3(r(t, 0), r(t, 1), r(t, 2));
    for (int j = 0; j < kCanonicalBones; ++j) c.rot(t, j) = glm::quat(q(t, j, 3), q(t, j, 0), q(t, j, 1), q(t, j, 2));
  }
  return c;
}

py::dict clip_to_dict(const MotionClip& c) {
  const int T = c.frames();
  py::array_t<double> root({T, 3});
  py::array_t<double> quats({T, kCanonicalBones, 4});
  auto r = root.mutable_unchecked<2>();
  auto q = quats.mutable_unchecked<3>();
  for (int t = 0; t < T; ++t) {
    for (int k = 0; k < 3; ++k) r(t, k) = c.root_positions[t][k];
    for (int j = 0; j < kCanonicalBones; ++j) {
      const glm::quat& g = c.rot(t, j);
      q(t, j, 0) = g.x, q(t, j, 1) = g.y, q(t, j, 2) = g.z, q(t, j, 3) = g.w;
    }
  }
  py::list parts;
  for (bool p : c.parts) parts.append(p);
  py::dict meta;
  meta["source"] = c.meta.source;
  meta["file"] = c.meta.file;
  meta["licence"] = c.meta.licence;
  meta["speaker"] = c.meta.speaker;
  meta["emotion"] = c.meta.emotion;
  py::dict d;
  d["fps"] = c.fps;
  d["root"] = root;
  d["quats"] = quats;
  d["parts"] = parts;
  d["meta"] = meta;
  return d;
}

}  // namespace

PYBIND11_MODULE(motus_motion_native, m) {
  m.doc() = "motus motion: canonical skeleton, representation, BVH import/export (C++ runtime)";
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<ArgumentError>(m, "ArgumentError", PyExc_ValueError);
  m.attr("REP_DIM") = kRepDim;
  m.attr("N_BONES") = kCanonicalBones;
  m.attr("REP_VERSION") = kRepVersion;
  m.def("part_columns", [] {
    py::dict d;
    for (int p = 0; p < kPartCount; ++p)
      d[py::str(std::string(part_name(static_cast<Part>(p))))] =
          py::make_tuple(rep_layout().parts[p].begin, rep_layout().parts[p].end);
    return d;
  });
  m.def("bone_names", [] {
    std::vector<std::string> n;
    for (const auto& b : canonical_skeleton().bones) n.push_back(b.name);
    return n;
  });
  m.def(
      "encode",
      [](F64 root, F64 quats, double fps) {
        MotionClip c = clip_from_arrays(root, quats, fps);
        std::vector<float> rep = encode(c);
        py::array_t<float> out({c.frames(), kRepDim});
        std::copy(rep.begin(), rep.end(), out.mutable_data());
        return out;
      },
      py::arg("root"), py::arg("quats"), py::arg("fps"));
  m.def(
      "decode",
      [](F32 rep, double fps, std::tuple<float, float, float> start) {
        if (rep.ndim() != 2 || rep.shape(1) != kRepDim) throw InputError("rep", "must be (T," + std::to_string(kRepDim) + ")");
        RootStart s{std::get<0>(start), std::get<1>(start), std::get<2>(start)};
        MotionClip c = decode(std::span<const float>(rep.data(), rep.size()), static_cast<int>(rep.shape(0)), fps, s);
        return clip_to_dict(c);
      },
      py::arg("rep"), py::arg("fps"), py::arg("start") = std::make_tuple(0.f, 0.f, 0.f));
  m.def(
      "smooth_rep",
      [](F32 rep, double cutoff_hz, double fps, bool aligned) {
        if (rep.ndim() != 2 || rep.shape(1) != kRepDim) throw InputError("rep", "must be (T," + std::to_string(kRepDim) + ")");
        const int T = static_cast<int>(rep.shape(0));
        MotionClip c = decode(std::span<const float>(rep.data(), rep.size()), T, fps, RootStart{});
        if (aligned) {
          AlignedPoseSmoother smoother(cutoff_hz, fps);
          // Emitted frames are always behind the one being read, so the clip is filtered in place.
          auto emit = [&](TimedPose&& tp) { c.set_pose(static_cast<int>(tp.frame), tp.pose); };
          for (int t = 0; t < T; ++t) {
            TimedPose tp;
            tp.frame = t;
            tp.pose = c.pose(t);
            smoother.push(std::move(tp), emit);
          }
          smoother.flush(emit);
        } else {
          PoseSmoother smoother(cutoff_hz, fps);
          for (int t = 0; t < T; ++t) {
            Pose p = c.pose(t);
            smoother.apply(p);
            c.set_pose(t, p);
          }
        }
        std::vector<float> out = encode(c);
        py::array_t<float> arr({T, kRepDim});
        std::copy(out.begin(), out.end(), arr.mutable_data());
        return arr;
      },
      py::arg("rep"), py::arg("cutoff_hz"), py::arg("fps") = 30.0, py::arg("aligned") = true,
      "The runtime's output low-pass applied to a (T, D) representation: decoded, filtered pose by pose, "
      "re-encoded. aligned=True: as offline render publishes it (lag taken out, AlignedPoseSmoother); "
      "False: as live does (causal PoseSmoother)");
  m.def(
      "read_bvh", [](const std::string& path) { return clip_to_dict(read_bvh(path)); }, py::arg("path"),
      "BVH retargeted to the canonical skeleton: dict(fps, root (T,3), quats (T,J,4) xyzw, parts, meta)");
  m.def(
      "read_motion", [](const std::string& path) { return clip_to_dict(read_motion_file(path)); }, py::arg("path"),
      "Any supported motion file (.bvh, SMPL-X .npz, ZEGGS 9-joint .npy) by the C++ importers (motus convert's)");
  m.def(
      "check_bvh",
      [](const std::string& path) {
        BvhData b = load_bvh(path);
        BoneMap map = auto_map_bones(b.skeleton, path, 1, 1, &b.motion);
        MotionClip c = to_canonical(b.skeleton, b.motion, map, {}, path);
        DirectionCheck d = check_directions(b.skeleton, b.motion, map, c, {});
        py::dict out;
        out["max_degrees"] = d.max_degrees;
        out["mean_degrees"] = d.mean_degrees;
        out["worst_bone"] = d.worst_bone;
        out["segments"] = d.segments;
        py::dict mapping;
        for (int i = 0; i < kCanonicalBones; ++i)
          if (map[i] >= 0) mapping[py::str(canonical_skeleton().bones[i].name)] = b.skeleton.names[map[i]];
        out["map"] = mapping;
        return out;
      },
      py::arg("path"), "Retarget a BVH and measure bone-direction agreement with the source by FK");
  m.def(
      "write_bvh",
      [](const std::string& path, double fps, F64 root, F64 quats) { write_bvh(clip_from_arrays(root, quats, fps), path); },
      py::arg("path"), py::arg("fps"), py::arg("root"), py::arg("quats"));
  m.def(
      "retarget",
      [](std::vector<std::string> names, std::vector<int> parents, F64 offsets, double fps, F64 quats, F64 translations,
         std::optional<std::map<std::string, int>> mapping, int up_axis, const std::string& source) {
        SourceSkeleton sk;
        const int S = static_cast<int>(names.size());
        if (static_cast<int>(parents.size()) != S || offsets.ndim() != 2 || offsets.shape(0) != S || offsets.shape(1) != 3)
          throw InputError(source, "names, parents and offsets (S,3) must agree");
        sk.names = names;
        sk.parents = parents;
        sk.end_sites.resize(S);
        for (int j = 0; j < S; ++j) {
          if (parents[j] >= j) throw InputError(source, "parents must come before children");
          sk.offsets.push_back({offsets.at(j, 0), offsets.at(j, 1), offsets.at(j, 2)});
        }
        if (quats.ndim() != 3 || quats.shape(1) != S || quats.shape(2) != 4 || translations.ndim() != 3 ||
            translations.shape(0) != quats.shape(0) || translations.shape(1) != S || translations.shape(2) != 3)
          throw InputError(source, "quats (T,S,4) and translations (T,S,3) expected");
        SourceMotion mo;
        mo.fps = fps;
        mo.frames = static_cast<int>(quats.shape(0));
        auto q = quats.unchecked<3>();
        auto tr = translations.unchecked<3>();
        for (int t = 0; t < mo.frames; ++t)
          for (int j = 0; j < S; ++j) {
            mo.local.push_back(glm::normalize(glm::dquat(q(t, j, 3), q(t, j, 0), q(t, j, 1), q(t, j, 2))));
            mo.translation.push_back({tr(t, j, 0), tr(t, j, 1), tr(t, j, 2)});
          }
        BoneMap map;
        if (mapping) {
          map.fill(-1);
          for (auto& [canon, j] : *mapping) {
            int c = bone_index(canon);
            if (c < 0 || j < 0 || j >= S) throw InputError(source, "bad mapping entry " + canon);
            map[c] = j;
          }
        } else {
          map = auto_map_bones(sk, source, up_axis);
        }
        ConvertOptions opt;
        opt.up_axis = up_axis;
        MotionClip c = to_canonical(sk, mo, map, opt, source);
        DirectionCheck d = check_directions(sk, mo, map, c, opt);
        py::dict out = clip_to_dict(c);
        out["check_max_degrees"] = d.max_degrees;
        return out;
      },
      py::arg("names"), py::arg("parents"), py::arg("offsets"), py::arg("fps"), py::arg("quats"), py::arg("translations"),
      py::arg("mapping") = py::none(), py::arg("up_axis") = 1, py::arg("source") = "source",
      "Convert motion on any skeleton (local quats xyzw, local translations) to the canonical one");
}
