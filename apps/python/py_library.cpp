// motus_library: the conversational motion library for Python (the cross-validation reads its
// takes and searches it), and the runtime's GENEA proxies, so tests can hold the C++ and the
// Python definitions (training/motus_train/metrics.py) to the same numbers.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "runtime/error.h"
#include "runtime/motion/representation.h"
#include "runtime/retrieval/genea_metrics.h"
#include "runtime/retrieval/library.h"
#include "runtime/retrieval/library_build.h"
#include "runtime/retrieval/motion_descriptor.h"
#include "runtime/stream/features.h"

namespace py = pybind11;
using namespace motus;

namespace {

using F32 = py::array_t<float, py::array::c_style | py::array::forcecast>;

py::array_t<float> rows(const float* p, int64_t n, int64_t d) {
  py::array_t<float> a({n, d});
  std::copy(p, p + n * d, a.mutable_data());
  return a;
}

const float* rep_rows(const F32& rep, const char* what) {
  if (rep.ndim() != 2 || rep.shape(1) != kRepDim) throw InputError(what, "must be (T," + std::to_string(kRepDim) + ")");
  return rep.data();
}

JointPositions joints(const F32& p, const char* what) {
  if (p.ndim() != 3 || p.shape(2) != 3) throw InputError(what, "must be (T,J,3)");
  return {p.data(), static_cast<int>(p.shape(0)), static_cast<int>(p.shape(1))};
}

py::dict take_dict(const LibraryTake& t) {
  py::dict d;
  d["name"] = t.name;
  d["group"] = t.group;
  d["source"] = t.source;
  d["file"] = t.file;
  d["speech"] = t.speech;
  d["speaker"] = t.speaker;
  d["style"] = t.style;
  d["licence"] = t.licence;
  d["parts"] = t.parts;
  d["source_fps"] = t.source_fps;
  d["frames"] = t.frames;
  d["has_speech"] = t.has_speech();
  return d;
}

}  // namespace

PYBIND11_MODULE(motus_library, m) {
  m.doc() = "motus conversational motion library (C++ runtime): load, search, GENEA proxies";
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<ArgumentError>(m, "ArgumentError", PyExc_ValueError);
  m.attr("FORMAT_VERSION") = kLibraryFormatVersion;
  m.attr("EVAL_BONES") = std::vector<std::string>(kEvalBones.begin(), kEvalBones.end());
  m.attr("SAMPLE_STRIDE") = kSampleStride;

  py::class_<Library>(m, "Library")
      .def_static("load", &Library::load, py::arg("path"))
      .def_property_readonly("path", &Library::path)
      .def_property_readonly("frames", &Library::frames)
      .def_property_readonly("takes",
                             [](const Library& l) {
                               py::list out;
                               for (const auto& t : l.takes()) out.append(take_dict(t));
                               return out;
                             })
      .def("speakers", &Library::speakers)
      .def("takes_named", &Library::takes_named, py::arg("name"))
      .def(
          "take_with_speech",
          [](const Library& l, F32 features, const std::string& speaker) {
            if (features.ndim() != 2 || features.shape(1) != kFeatureDim) throw InputError("features", "must be (T,109)");
            return l.take_with_speech(features.data(), static_cast<int>(features.shape(0)), speaker);
          },
          py::arg("features"), py::arg("speaker"),
          "index of the take of `speaker` that holds this very speech (raw (T, 109) features), found by content; -1 if none")
      .def(
          "motion",
          [](const Library& l, int take) {
            auto s = l.motion(take);
            return rows(s.data(), static_cast<int64_t>(s.size() / kRepDim), kRepDim);
          },
          py::arg("take"), "(frames, REP_DIM) representation rows of a take")
      .def(
          "speech",
          [](const Library& l, int take) {
            auto s = l.speech(take);
            return rows(s.data(), static_cast<int64_t>(s.size() / kFeatureDim), kFeatureDim);
          },
          py::arg("take"), "(frames, 109) speech features of a take ((0, 109) when motion only)")
      .def(
          "search",
          [](const Library& l, F32 query, int k, const std::string& speaker, std::vector<int> exclude, bool speech,
             int min_gap) {
            WindowQuery q;
            q.on = speech ? MatchOn::Speech : MatchOn::Motion;
            std::vector<float> desc;
            if (speech) {
              if (query.ndim() != 2 || query.shape(1) != kFeatureDim) throw InputError("query", "must be (W,109) features");
              desc.assign(query.data(), query.data() + query.size());
            } else {
              desc = motion_descriptors(rep_rows(query, "query"), static_cast<int>(query.shape(0)), kFeatureFps);
            }
            q.descriptors = desc.data();
            q.frames = static_cast<int>(query.shape(0));
            q.k = k;
            q.speaker = speaker;
            q.exclude = std::move(exclude);
            q.min_gap = min_gap;
            py::list out;
            for (const WindowMatch& w : l.search(q)) out.append(py::make_tuple(w.take, w.start, w.distance));
            return out;
          },
          py::arg("query"), py::arg("k") = 1, py::arg("speaker") = "", py::arg("exclude") = std::vector<int>{},
          py::arg("speech") = false, py::arg("min_gap") = 0,
          "k nearest windows of a (W, REP_DIM) motion window (or (W, 109) features with speech=True): "
          "[(take, start, distance)], nearest first; min_gap > 0: no two in one take closer than that");

  m.def(
      "build",
      [](const std::string& data, const std::string& out, std::vector<std::string> exclude,
         std::vector<std::string> licences) {
        LibraryBuildOptions o;
        o.data = data;
        o.exclude = std::move(exclude);
        o.licences = std::move(licences);
        const LibraryBuildSummary s = build_library(o, out);
        py::dict d;
        d["takes"] = s.takes;
        d["speech_takes"] = s.speech_takes;
        d["frames"] = s.frames;
        d["skipped"] = s.skipped;
        return d;
      },
      py::arg("data"), py::arg("out"), py::arg("exclude") = std::vector<std::string>{},
      py::arg("licences") = std::vector<std::string>{}, "What `motus library build` does");
  m.def(
      "eval_positions",
      [](F32 rep) {
        const int T = static_cast<int>(rep.shape(0));
        const std::vector<float> p = eval_positions(rep_rows(rep, "rep"), T);
        py::array_t<float> a({T, kEvalJoints, 3});
        std::copy(p.begin(), p.end(), a.mutable_data());
        return a;
      },
      py::arg("rep"), "(T, 11, 3) hips-relative eval-bone positions (motus_train.fgd.eval_positions)");
  m.def(
      "mean_acceleration", [](F32 p, double fps) { return mean_acceleration(joints(p, "pos"), fps); }, py::arg("pos"),
      py::arg("fps") = 30.0);
  m.def(
      "mean_jerk", [](F32 p, double fps) { return mean_jerk(joints(p, "pos"), fps); }, py::arg("pos"),
      py::arg("fps") = 30.0);
  m.def(
      "speed_hellinger",
      [](F32 p, F32 r, double fps, int bins) { return speed_hellinger(joints(p, "pos"), joints(r, "ref"), fps, bins); },
      py::arg("pos"), py::arg("ref"), py::arg("fps") = 30.0, py::arg("bins") = 32);
  m.def(
      "speed_follow",
      [](F32 p, F32 r, double fps, double window_s) { return speed_follow(joints(p, "pos"), joints(r, "ref"), fps, window_s); },
      py::arg("pos"), py::arg("ref"), py::arg("fps") = 30.0, py::arg("window_s") = 2.0);
}
