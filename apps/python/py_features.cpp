// motus_features: the runtime's own feature extractor for training, so the model learns on
// exactly the features it will see at inference.
#include "runtime/error.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"
#include "runtime/stream/lipsync.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace {

py::array_t<float> to_frames(std::vector<float>&& v) {
  auto* heap = new std::vector<float>(std::move(v));
  py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<float>*>(p); });
  const py::ssize_t rows = static_cast<py::ssize_t>(heap->size() / motus::kFeatureDim);
  return py::array_t<float>({rows, static_cast<py::ssize_t>(motus::kFeatureDim)},
                            {static_cast<py::ssize_t>(motus::kFeatureDim * sizeof(float)), static_cast<py::ssize_t>(sizeof(float))},
                            heap->data(), owner);
}

}  // namespace

PYBIND11_MODULE(motus_features, m) {
  m.doc() = "motus speech features (runtime/stream/FEATURES.md): 30 fps x 109 from 16 kHz mono audio";
  m.attr("VERSION") = motus::kFeaturesVersion;
  m.attr("DIM") = motus::kFeatureDim;
  m.attr("FPS") = motus::kFeatureFps;
  m.attr("SAMPLE_RATE") = motus::kAudioRate;
  m.attr("LOOKAHEAD_SAMPLES") = motus::FeatureExtractor::lookahead_samples();
  py::register_exception<motus::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<motus::ArgumentError>(m, "ArgumentError", PyExc_ValueError);

  m.def(
      "load_audio",
      [](const std::string& path) {
        std::vector<float> x;
        {
          py::gil_scoped_release nogil;
          x = motus::load_audio_16k(path);
        }
        auto* heap = new std::vector<float>(std::move(x));
        py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<float>*>(p); });
        // Shape and strides spelled out: the (count, ptr, base) overload can pick a zero stride.
        return py::array_t<float>(std::vector<py::ssize_t>{static_cast<py::ssize_t>(heap->size())},
                                  std::vector<py::ssize_t>{static_cast<py::ssize_t>(sizeof(float))}, heap->data(), owner);
      },
      py::arg("path"), "Decode any audio file to float32 mono 16 kHz (same decoder and resampler as the runtime)");

  m.def(
      "extract",
      [](py::array_t<float, py::array::c_style | py::array::forcecast> samples) {
        if (samples.ndim() != 1) throw motus::InputError("samples", "expected a 1-D float32 array of 16 kHz mono audio");
        const float* p = samples.data();
        const size_t n = static_cast<size_t>(samples.shape(0));
        std::vector<float> f;
        {
          py::gil_scoped_release nogil;
          f = motus::extract_features(p, n);
        }
        return to_frames(std::move(f));
      },
      py::arg("samples"), "Features of a whole 16 kHz mono signal: float32 array (T, 109), T = ceil(3 N / 1600)");

  py::class_<motus::FeatureExtractor>(m, "FeatureExtractor", "Streaming extractor: push chunks, pop frames")
      .def(py::init<>())
      .def(
          "push",
          [](motus::FeatureExtractor& fx, py::array_t<float, py::array::c_style | py::array::forcecast> samples) {
            if (samples.ndim() != 1) throw motus::InputError("samples", "expected a 1-D float32 array");
            fx.push(samples.data(), static_cast<size_t>(samples.shape(0)));
          },
          py::arg("samples"))
      .def("pop",
           [](motus::FeatureExtractor& fx) {
             std::vector<float> f;
             fx.pop(f);
             return to_frames(std::move(f));
           })
      .def("finish", &motus::FeatureExtractor::finish)
      .def("reset", &motus::FeatureExtractor::reset)
      .def_property_readonly_static("lookahead_samples",
                                    [](py::object) { return motus::FeatureExtractor::lookahead_samples(); });

  m.def("frame_count", [](int64_t n) { return motus::frame_count(n); }, py::arg("num_samples"));

  m.def(
      "lipsync",
      [](py::array_t<float, py::array::c_style | py::array::forcecast> samples) {
        if (samples.ndim() != 1) throw motus::InputError("samples", "expected a 1-D float32 array of 16 kHz mono audio");
        const size_t n = static_cast<size_t>(samples.shape(0));
        const int64_t frames = motus::frame_count(static_cast<int64_t>(n));
        std::vector<motus::Vowels> t = motus::lipsync_track(samples.data(), n, frames);
        py::array_t<float> out({static_cast<py::ssize_t>(frames), static_cast<py::ssize_t>(5)});
        for (int64_t f = 0; f < frames; ++f)
          for (int v = 0; v < 5; ++v) out.mutable_at(f, v) = t[static_cast<size_t>(f)][static_cast<size_t>(v)];
        return out;
      },
      py::arg("samples"), "The runtime's lip sync of a whole 16 kHz signal: (T, 5) weights of A, I, U, E, O per 30 fps frame");
}
