// motus._native: the runtime behind the `motus` Python package (apps/python/motus/). Thin: it
// converts arrays and options, releases the GIL around the model, and turns the runtime's
// one-line errors into Python's exceptions (InputError -> ValueError, or FileNotFoundError for a
// path that is not there; RuntimeError -> RuntimeError). Streams go through the C ABI
// (include/motus.h), so Python gets the C library's semantics and guarantees exactly.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "apps/batch/batch_run.h"
#include "apps/batch/manifest.h"
#include "apps/batch/motion_files.h"
#include "apps/batch/render_job.h"
#include "apps/plugin/motus_c_bridge.h"
#include "include/motus.h"
#include "runtime/complete/completion_job.h"
#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/model/sampler_resolve.h"
#include "runtime/motion/capture_import.h"
#include "runtime/motion/skeleton.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/resample.h"
#include "runtime/stream/scheduler_model.h"

namespace py = pybind11;
namespace fs = std::filesystem;
using namespace motus;

namespace {

using F32 = py::array_t<float, py::array::c_style | py::array::forcecast>;

struct PathNotFound : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void require_file(const std::string& path, const char* what) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw PathNotFound(path + ": " + what + " not found");
}

// Speech as the runtime wants it: mono float at 16 kHz, from a file or from an array.
std::vector<float> speech_16k(const py::object& audio, std::optional<int> rate) {
  if (py::isinstance<py::str>(audio) || py::hasattr(audio, "__fspath__")) {
    const std::string path = py::str(py::module_::import("os").attr("fspath")(audio));
    if (rate) throw InputError("sample_rate", "is for arrays; a file says its own rate");
    require_file(path, "audio file");
    py::gil_scoped_release nogil;
    return load_audio_16k(path);
  }
  F32 a = py::cast<F32>(audio);
  if (a.ndim() != 1) throw InputError("audio", "must be a 1-D array of mono samples (got " + std::to_string(a.ndim()) + " dimensions)");
  if (!rate) throw InputError("sample_rate", "is required with an array of samples");
  if (*rate < Resampler::kMinRate || *rate > 192000) throw InputError("sample_rate", std::to_string(*rate) + " is outside 8000..192000");
  const float* p = a.data();
  const size_t n = static_cast<size_t>(a.shape(0));
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(p[i])) throw InputError("audio", "sample " + std::to_string(i) + " is not a finite number");
  std::vector<float> out;
  py::gil_scoped_release nogil;
  Resampler rs(*rate, kAudioRate);
  if (rs.passthrough()) return std::vector<float>(p, p + n);
  rs.process(p, n, out, true);
  return out;
}

py::dict clip_arrays(const MotionClip& clip, const std::vector<FaceWeights>* faces) {
  const py::ssize_t T = clip.frames(), J = kCanonicalBones, K = kFacePresets;
  F32 rot({T, J, py::ssize_t{4}}), root({T, py::ssize_t{3}});
  float* r = rot.mutable_data();
  for (py::ssize_t f = 0; f < T; ++f)
    for (py::ssize_t j = 0; j < J; ++j) {
      const glm::quat& q = clip.rot(static_cast<int>(f), static_cast<int>(j));
      float* o = r + (f * J + j) * 4;
      o[0] = q.x, o[1] = q.y, o[2] = q.z, o[3] = q.w;
    }
  for (py::ssize_t f = 0; f < T; ++f) {
    root.mutable_data()[f * 3 + 0] = clip.root_positions[f].x;
    root.mutable_data()[f * 3 + 1] = clip.root_positions[f].y;
    root.mutable_data()[f * 3 + 2] = clip.root_positions[f].z;
  }
  py::dict d;
  d["fps"] = clip.fps;
  d["rotations"] = rot;
  d["root_position"] = root;
  if (faces) {
    F32 face({T, K});
    std::fill_n(face.mutable_data(), T * K, 0.0f);
    for (py::ssize_t f = 0; f < T && f < static_cast<py::ssize_t>(faces->size()); ++f)
      std::copy((*faces)[f].w.begin(), (*faces)[f].w.end(), face.mutable_data() + f * K);
    d["face"] = face;
  } else {
    d["face"] = py::none();
  }
  return d;
}

MotionClip clip_from(F32 rotations, F32 root_position, double fps) {
  if (rotations.ndim() != 3 || rotations.shape(1) != kCanonicalBones || rotations.shape(2) != 4)
    throw InputError("rotations", "must be (T, " + std::to_string(kCanonicalBones) + ", 4) quaternions x, y, z, w");
  const int T = static_cast<int>(rotations.shape(0));
  if (root_position.ndim() != 2 || root_position.shape(0) != T || root_position.shape(1) != 3)
    throw InputError("root_position", "must be (T, 3) with the same T as rotations");
  if (!(fps > 0 && fps <= 1000)) throw InputError("fps", "must be in 0..1000");
  MotionClip c;
  c.fps = fps;
  c.resize(T);
  const float* r = rotations.data();
  for (int f = 0; f < T; ++f) {
    for (int j = 0; j < kCanonicalBones; ++j) {
      const float* q = r + (static_cast<size_t>(f) * kCanonicalBones + j) * 4;
      c.rot(f, j) = glm::quat(q[3], q[0], q[1], q[2]);
    }
    const float* p = root_position.data() + static_cast<size_t>(f) * 3;
    c.root_positions[f] = glm::vec3(p[0], p[1], p[2]);
  }
  return c;
}

std::vector<FaceWeights> faces_from(const std::optional<F32>& face, int frames) {
  std::vector<FaceWeights> out;
  if (!face) return out;
  if (face->ndim() != 2 || face->shape(0) != frames || face->shape(1) != kFacePresets)
    throw InputError("face", "must be (T, " + std::to_string(kFacePresets) + ") with the same T as rotations");
  out.resize(static_cast<size_t>(frames));
  for (int f = 0; f < frames; ++f) {
    std::copy_n(face->data() + static_cast<size_t>(f) * kFacePresets, kFacePresets, out[f].w.begin());
    out[f].valid = true;
  }
  return out;
}

batch::RenderSettings settings(std::optional<int> steps, std::optional<float> guidance, const std::string& emotion,
                               const std::string& identity, uint64_t seed, std::optional<double> smooth,
                               const std::string& root, const std::string& sampler, const std::string& uncond, int threads,
                               const std::string& retrieval = "", std::optional<float> retrieval_strength = {},
                               const std::string& library = "") {
  batch::RenderSettings s;
  s.retrieval = retrieval;
  s.retrieval_strength = retrieval_strength;
  s.library = library;
  s.steps = steps;
  s.guidance = guidance;
  s.emotion = emotion;
  s.identity = identity;
  s.seed = seed;
  s.smooth_hz = smooth;
  s.root = root;
  s.sampler = sampler;
  s.uncond = uncond;
  s.threads = threads;
  return s;
}

// Raises the Python exception for a C API status (the stream's own message).
void check_status(int st, const char* message) {
  if (st >= 0) return;
  const std::string m = message && *message ? message : motus_status_str(st);
  if (st == MOTUS_ERR_INVALID_ARGUMENT || st == MOTUS_ERR_BAD_INPUT) throw py::value_error(m);
  if (st == MOTUS_ERR_OUT_OF_MEMORY) throw std::bad_alloc();
  throw std::runtime_error(m);
}

struct PyModel {
  std::shared_ptr<const Model> model;
  std::string path;
  explicit PyModel(const std::string& p) : path(p) {
    require_file(p, "model file");
    py::gil_scoped_release nogil;
    model = std::shared_ptr<const Model>(Model::load(p));
  }
};

struct PyStream {
  motus_stream* s = nullptr;
  ~PyStream() { close(); }
  void close() {
    if (s) {
      py::gil_scoped_release nogil;
      motus_stream_free(s);
      s = nullptr;
    }
  }
  motus_stream* get() {
    if (!s) throw py::value_error("the stream is closed");
    return s;
  }
};

py::dict result_dict(const batch::ItemResult& r) {
  py::dict d;
  d["id"] = r.id;
  d["audio"] = r.audio;
  d["line"] = r.line;
  d["status"] = r.status == batch::ItemResult::kRendered ? "rendered" : r.status == batch::ItemResult::kSkipped ? "skipped" : "failed";
  d["error"] = r.error;
  d["written"] = r.written;
  d["seconds"] = r.seconds;
  d["audio_seconds"] = r.audio_seconds;
  return d;
}

batch::ItemResult result_from(const py::dict& d) {
  batch::ItemResult r;
  r.id = py::cast<std::string>(d["id"]);
  r.audio = py::cast<std::string>(d["audio"]);
  r.line = py::cast<int>(d["line"]);
  const std::string st = py::cast<std::string>(d["status"]);
  r.status = st == "rendered" ? batch::ItemResult::kRendered : st == "skipped" ? batch::ItemResult::kSkipped : batch::ItemResult::kFailed;
  r.error = py::cast<std::string>(d["error"]);
  return r;
}

}  // namespace

PYBIND11_MODULE(_native, m) {
  m.doc() = "motus runtime (C++) for the motus Python package";
  static py::exception<PathNotFound> not_found_unused(m, "_PathNotFound", PyExc_FileNotFoundError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const PathNotFound& e) {
      PyErr_SetString(PyExc_FileNotFoundError, e.what());
    } catch (const UserError& e) {  // a bad file or argument; an argument is named by its keyword
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const RuntimeError& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });
  m.attr("version") = MOTUS_VERSION;
  m.attr("source_dir") = MOTUS_SOURCE_DIR;

  m.def("bone_names", [] {
    std::vector<std::string> v;
    for (const Bone& b : canonical_skeleton().bones) v.push_back(b.name);
    return v;
  });
  m.def("bone_parents", [] { return canonical_skeleton().parents(); });
  m.def("face_names", [] { return std::vector<std::string>(kFacePresetNames.begin(), kFacePresetNames.end()); });

  py::class_<PyModel, std::shared_ptr<PyModel>>(m, "Model")
      .def(py::init<const std::string&>(), py::arg("path"))
      .def_readonly("path", &PyModel::path)
      .def_property_readonly("emotions", [](const PyModel& pm) { return pm.model->config().emotions; })
      .def_property_readonly("identities", [](const PyModel& pm) { return pm.model->config().identities; })
      .def_property_readonly("defaults", [](const PyModel& pm) {
        const ModelConfig& c = pm.model->config();
        py::dict d;
        d["offline_steps"] = c.default_steps(false);
        d["live_steps"] = c.default_steps(true);
        d["offline_guidance"] = c.default_guidance(false);
        d["live_guidance"] = c.default_guidance(true);
        d["smooth_hz"] = c.smooth_hz;
        d["live_smooth_hz"] = c.default_smooth(true);
        d["fps"] = c.fps;
        return d;
      })
      .def("render",
           [](const PyModel& pm, const py::object& audio, std::optional<int> rate, std::optional<int> steps,
              std::optional<float> guidance, const std::string& emotion, const std::string& identity, uint64_t seed,
              std::optional<double> smooth, const std::string& root, const std::string& sampler,
              const std::string& uncond, int threads, const std::string& retrieval,
              std::optional<float> retrieval_strength, const std::string& library) {
             const batch::RenderSettings s = settings(steps, guidance, emotion, identity, seed, smooth, root, sampler, uncond,
                                                      threads, retrieval, retrieval_strength, library);
             batch::check_settings(*pm.model, s);
             const std::vector<float> pcm = speech_16k(audio, rate);
             if (pcm.empty()) throw InputError("audio", "has no samples");
             batch::RenderedMotion r;
             {
               py::gil_scoped_release nogil;
               r = batch::render_speech(pm.model, pcm, s);
             }
             return clip_arrays(r.clip, &r.faces);
           },
           py::arg("audio"), py::arg("sample_rate") = py::none(), py::arg("steps") = py::none(),
           py::arg("guidance") = py::none(), py::arg("emotion") = "0", py::arg("identity") = "0", py::arg("seed") = 0,
           py::arg("smooth") = py::none(), py::arg("root") = "pinned", py::arg("sampler") = "ddim",
           py::arg("uncond") = "", py::arg("threads") = 0, py::arg("retrieval") = "",
           py::arg("retrieval_strength") = py::none(), py::arg("library") = "")
      .def("complete",
           [](const PyModel& pm, F32 rotations, F32 root_position, double fps, const std::vector<std::string>& fill,
              double extend, const std::string& parts, bool missing_parts, const py::object& audio,
              std::optional<int> audio_rate, std::optional<int> steps, std::optional<float> guidance,
              const std::string& emotion, const std::string& identity, uint64_t seed, std::optional<double> smooth,
              int threads) {
             CompletionJob job;
             for (const std::string& f : fill) job.request.fills.push_back(parse_span(f, "fill"));
             if (!parts.empty()) job.request.parts = parse_parts(parts, "parts");
             if (!(extend >= 0 && extend <= 3600)) throw InputError("extend", "must be in 0..3600 seconds");
             job.request.extend_seconds = extend;
             job.request.auto_missing = missing_parts;
             if (!audio.is_none()) job.pcm16k = speech_16k(audio, audio_rate);
             job.has_audio = !audio.is_none();
             job.steps = steps;
             job.guidance = guidance;
             job.smooth_hz = smooth;
             job.emotion = emotion;
             job.identity = identity;
             job.seed = seed;
             job.threads = threads;
             const MotionClip clip = clip_from(rotations, root_position, fps);
             MotionClip out;
             {
               py::gil_scoped_release nogil;
               out = run_completion(pm.model, clip, job, "motion");
             }
             return clip_arrays(out, nullptr);
           },
           py::arg("rotations"), py::arg("root_position"), py::arg("fps"), py::arg("fill"), py::arg("extend"),
           py::arg("parts"), py::arg("missing_parts"), py::arg("audio"), py::arg("sample_rate"), py::arg("steps"),
           py::arg("guidance"), py::arg("emotion"), py::arg("identity"), py::arg("seed"), py::arg("smooth"),
           py::arg("threads"));

  m.def("read_motion", [](const std::string& path) {
    require_file(path, "motion file");
    MotionClip c;
    {
      py::gil_scoped_release nogil;
      c = read_motion_file(path);
    }
    return clip_arrays(c, nullptr);
  });
  m.def("write_bvh", [](F32 rotations, F32 root_position, double fps, const std::string& path) {
    const MotionClip c = clip_from(rotations, root_position, fps);
    py::gil_scoped_release nogil;
    batch::write_bvh_file(c, path);
  });
  m.def("write_npz", [](F32 rotations, F32 root_position, double fps, std::optional<F32> face, const std::string& path) {
    const MotionClip c = clip_from(rotations, root_position, fps);
    const std::vector<FaceWeights> faces = faces_from(face, c.frames());
    py::gil_scoped_release nogil;
    batch::write_npz_file(c, faces, path);
  });
  m.def("write_video",
        [](F32 rotations, F32 root_position, double fps, std::optional<F32> face, const std::string& path,
           const std::string& avatar, int width, int height, const std::string& audio) {
          const MotionClip c = clip_from(rotations, root_position, fps);
          const std::vector<FaceWeights> faces = faces_from(face, c.frames());
          if (!avatar.empty()) require_file(avatar, "avatar");
          if (!audio.empty()) require_file(audio, "audio file");
          if (width < 16 || width > 7680 || height < 16 || height > 4320)
            throw InputError("size", std::to_string(width) + "x" + std::to_string(height) + " is outside 16x16..7680x4320");
          py::gil_scoped_release nogil;
          batch::write_video_file(c, faces, batch::VideoSpec{avatar, width, height, audio}, path);
        });

  // ---- batch: the same item rules as `motus batch` (apps/batch/) ----
  m.def("read_manifest", [](const std::string& path) {
    require_file(path, "manifest");
    std::vector<py::dict> out;
    for (const batch::BatchItem& it : batch::read_manifest(path)) {
      py::dict d;
      d["line"] = it.line;
      d["id"] = it.id;
      d["audio"] = it.audio;
      if (it.emotion) d["emotion"] = *it.emotion;
      if (it.identity) d["identity"] = *it.identity;
      if (it.seed) d["seed"] = *it.seed;
      if (it.steps) d["steps"] = *it.steps;
      if (it.guidance) d["guidance"] = *it.guidance;
      if (it.smooth) d["smooth"] = *it.smooth;
      if (!it.outputs.empty()) d["outputs"] = it.outputs;
      if (!it.avatar.empty()) d["avatar"] = it.avatar;
      if (!it.error.empty()) d["error"] = it.error;
      out.push_back(d);
    }
    return out;
  });
  m.def("run_item",
        [](const PyModel& pm, const std::string& item_json, const std::string& base_dir, int line,
           const std::string& out_dir, const std::vector<std::string>& outputs, const std::string& avatar, int width,
           int height, const std::string& worker, int threads, const std::string& error, const std::string& library) {
          batch::BatchItem it = batch::item_from_json(item_json, base_dir, line);
          if (!error.empty() && it.error.empty()) it.error = error;
          batch::BatchOptions o;
          o.out_dir = out_dir;
          o.outputs = outputs;
          o.avatar = avatar;
          o.width = width;
          o.height = height;
          o.worker = worker;
          o.defaults.threads = threads;
          o.defaults.library = library;  // the default library, as `motus batch` resolves it ("" = none)
          batch::ItemResult r;
          {
            py::gil_scoped_release nogil;
            fs::create_directories(out_dir);
            r = batch::run_item(pm.model, it, o);
            batch::journal(r, o);
          }
          return result_dict(r);
        });
  m.def("item_outputs", [](const std::string& item_json, const std::vector<std::string>& outputs) {
    // The file names an item commits (ID.bvh, ...), by `motus batch`'s rules; none for a bad item.
    const batch::BatchItem it = batch::item_from_json(item_json, "", 0);
    batch::BatchOptions o;
    o.outputs = outputs;
    return it.error.empty() ? batch::item_outputs(it, o) : std::vector<std::string>{};
  });
  m.def("parse_outputs", [](const std::string& text) { return batch::parse_outputs(text, "outputs"); });
  m.def("write_failures", [](const std::vector<py::dict>& results, const std::string& out_dir) {
    std::vector<batch::ItemResult> rs;
    for (const py::dict& d : results) rs.push_back(result_from(d));
    batch::write_failures(rs, out_dir);
  });

  // ---- streams: the C ABI ----
  py::class_<PyStream>(m, "Stream")
      .def(py::init([](const PyModel& pm, const std::string& mode, int threads, std::optional<int> steps,
                       std::optional<float> guidance, const std::string& emotion, const std::string& identity,
                       uint64_t seed, const std::string& space, const std::string& retrieval,
                       std::optional<float> retrieval_strength, const std::string& library) {
             motus_params p = motus_default_params();
             if (mode == "live") p.mode = MOTUS_MODE_LIVE;
             else if (mode == "offline") p.mode = MOTUS_MODE_OFFLINE;
             else throw py::value_error("mode: '" + mode + "' is not a mode (live, offline)");
             if (space == "canonical") p.space = MOTUS_SPACE_CANONICAL;
             else if (space == "unity") p.space = MOTUS_SPACE_UNITY;
             else throw py::value_error("space: '" + space + "' is not a space (canonical, unity)");
             p.threads = threads;
             p.sampler_steps = steps.value_or(0);
             p.guidance = guidance.value_or(-1.0f);
             p.emotion = resolve_style_name(pm.model->config().emotions, emotion, "emotion");
             p.identity = resolve_style_name(pm.model->config().identities, identity, "identity");
             p.seed = seed;
             // The C API's retrieval enum: DEFAULT, then Off, Inpaint, Guide, Init (motus.h).
             if (!retrieval.empty()) p.retrieval = static_cast<motus_retrieval>(static_cast<int>(parse_retrieval(retrieval)) + 1);
             if (retrieval_strength) {
               check_retrieval_strength(*retrieval_strength, "retrieval_strength");
               if (*retrieval_strength == 0.0f) p.retrieval = MOTUS_RETRIEVAL_OFF;  // 0 = no effect, as off
               p.retrieval_strength = *retrieval_strength;
             }
             if (!library.empty()) p.library = library.c_str();
             auto st = std::make_unique<PyStream>();
             motus_model* mm = capi::wrap_model(pm.model);
             int rc;
             {
               py::gil_scoped_release nogil;
               rc = motus_stream_create(mm, &p, &st->s);
             }
             const std::string why = motus_last_error(nullptr);
             motus_model_free(mm);
             check_status(rc, why.c_str());
             return st;
           }),
           py::arg("model"), py::arg("mode") = "live", py::arg("threads") = 0, py::arg("steps") = py::none(),
           py::arg("guidance") = py::none(), py::arg("emotion") = "0", py::arg("identity") = "0", py::arg("seed") = 0,
           py::arg("space") = "canonical", py::arg("retrieval") = "", py::arg("retrieval_strength") = py::none(),
           py::arg("library") = "")
      .def("feed",
           [](PyStream& ps, F32 samples, int rate) {
             if (samples.ndim() != 1) throw py::value_error("samples must be a 1-D array of mono samples");
             motus_stream* s = ps.get();
             int rc;
             {
               py::gil_scoped_release nogil;
               rc = motus_stream_feed_audio(s, samples.data(), static_cast<size_t>(samples.shape(0)), rate);
             }
             if (rc == MOTUS_ERR_AUDIO_DROPPED) return false;
             check_status(rc, motus_stream_last_error(s));
             return true;
           },
           py::arg("samples"), py::arg("rate"))
      .def("finish",
           [](PyStream& ps) {
             motus_stream* s = ps.get();
             int rc;
             {
               py::gil_scoped_release nogil;
               rc = motus_stream_finish(s);
             }
             check_status(rc, motus_stream_last_error(s));
           })
      .def("poll",
           [](PyStream& ps, double now) -> py::object {
             motus_stream* s = ps.get();
             motus_pose pose;
             int rc;
             {
               py::gil_scoped_release nogil;
               rc = motus_stream_poll_pose(s, now, &pose);
             }
             if (rc == MOTUS_NOT_READY) return py::none();
             check_status(rc, motus_stream_last_error(s));
             F32 rot({py::ssize_t{MOTUS_BONE_COUNT}, py::ssize_t{4}}), root({py::ssize_t{3}}), ex({py::ssize_t{MOTUS_EXPRESSION_COUNT}});
             std::copy_n(&pose.rotations[0][0], MOTUS_BONE_COUNT * 4, rot.mutable_data());
             std::copy_n(pose.root_position, 3, root.mutable_data());
             std::copy_n(pose.expressions, MOTUS_EXPRESSION_COUNT, ex.mutable_data());
             return py::make_tuple(pose.time, root, rot, ex);
           },
           py::arg("now"))
      .def("set_style",
           [](PyStream& ps, int emotion, int identity) {
             motus_stream* s = ps.get();
             const int rc = motus_stream_set_style(s, emotion, identity);
             check_status(rc, motus_stream_last_error(s));
           })
      .def("set_guidance",
           [](PyStream& ps, float g) {
             motus_stream* s = ps.get();
             const int rc = motus_stream_set_guidance(s, g);
             check_status(rc, motus_stream_last_error(s));
           })
      .def("set_smoothing",
           [](PyStream& ps, float hz) {
             motus_stream* s = ps.get();
             const int rc = motus_stream_set_smoothing(s, hz);
             check_status(rc, motus_stream_last_error(s));
           })
      .def("stats",
           [](PyStream& ps) {
             motus_stream* s = ps.get();
             motus_stats st{};
             st.size = sizeof st;
             const int rc = motus_stream_get_stats(s, &st);
             check_status(rc, motus_stream_last_error(s));
             py::dict d;
             d["latency_ms"] = st.latency_ms;
             d["median_latency_ms"] = st.median_latency_ms;
             d["deadline_misses"] = st.deadline_misses;
             d["poses_out"] = st.poses_out;
             d["audio_dropped"] = st.audio_dropped;
             d["audio_nonfinite"] = st.audio_nonfinite;
             d["audio_clipped"] = st.audio_clipped;
             d["poses_dropped"] = st.poses_dropped;
             d["sampler_steps"] = st.sampler_steps;
             d["guidance"] = st.guidance;
             d["window_ms"] = st.window_ms;
             d["window_budget_ms"] = st.window_budget_ms;
             return d;
           })
      .def("close", &PyStream::close);
}
