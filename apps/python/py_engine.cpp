// motus_engine: the C++ inference engine from Python, for parity tests against the PyTorch
// twin and for benchmarking. Arrays are float32, C-contiguous; shapes are checked here.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>

#include "runtime/error.h"
#include "runtime/model/cpu_features.h"
#include "runtime/model/generator.h"
#include "runtime/model/graph.h"
#include "runtime/model/model.h"
#include "runtime/model/noise.h"
#include "runtime/model/sampler.h"
#include "runtime/model/sampler_limits.h"
#include "runtime/model/sampler_resolve.h"
#include "runtime/motion/representation.h"
#include "runtime/retrieval/exemplar_retriever.h"
#include "runtime/stream/render_offline.h"
#include "runtime/thread_pool.h"

namespace py = pybind11;
using namespace motus;

namespace {

using F32 = py::array_t<float, py::array::c_style | py::array::forcecast>;
using I32 = py::array_t<int, py::array::c_style | py::array::forcecast>;

void expect_shape(const py::array& a, std::vector<py::ssize_t> shape, const char* name) {
  std::vector<py::ssize_t> got(a.shape(), a.shape() + a.ndim());
  if (got != shape) throw py::value_error(std::string(name) + " has the wrong shape");
}

struct Engine {
  std::shared_ptr<Model> model;
  std::unique_ptr<ThreadPool> pool;
  std::unique_ptr<Graph> graph;
  std::unique_ptr<Generator> gen;
  std::vector<float> known_part;
  Engine(const std::string& path, int threads)
      : model(Model::load(path)), pool(std::make_unique<ThreadPool>(threads)), graph(std::make_unique<Graph>(*model)) {}

  // One denoiser forward, the PyTorch model's signature (normalised inputs, x0 normalised out).
  F32 forward(F32 x_t, F32 t, F32 audio, I32 emotion, I32 identity, F32 keep, std::optional<F32> known,
              std::optional<F32> known_frame, const std::string& precision) {
    const ModelConfig& c = model->config();
    const ops::Precision prec = ops::parse_precision(precision);
    if (!Graph::supports(prec)) throw py::value_error("precision " + precision + " is not available on this CPU");
    graph->prepare(prec);
    if (x_t.ndim() != 3) throw py::value_error("x_t must be (B, T, D)");
    const int B = x_t.shape(0), T = x_t.shape(1);
    expect_shape(x_t, {B, T, c.rep_dim}, "x_t");
    expect_shape(t, {B}, "t");
    expect_shape(audio, {B, T, c.audio_dim}, "audio");
    expect_shape(emotion, {B}, "emotion");
    expect_shape(identity, {B}, "identity");
    expect_shape(keep, {B}, "keep");
    ForwardInputs in;
    in.batch = B;
    in.frames = T;
    in.x_t = x_t.data();
    in.t = t.data();
    in.audio = audio.data();
    in.emotion = emotion.data();
    in.identity = identity.data();
    in.keep = keep.data();
    if (known.has_value() != known_frame.has_value()) throw py::value_error("known and known_frame go together");
    if (known) {
      expect_shape(*known, {B, T, c.rep_dim}, "known");
      in.known = known->data();
      // (B, T): one flag per frame, spread to every part; (B, T, P): per part.
      const int P = c.n_parts();
      if (known_frame->ndim() == 2) {
        expect_shape(*known_frame, {B, T}, "known_frame");
        known_part.resize(static_cast<size_t>(B) * T * P);
        for (long r = 0; r < static_cast<long>(B) * T; ++r)
          std::fill_n(known_part.begin() + r * P, P, known_frame->data()[r]);
      } else {
        expect_shape(*known_frame, {B, T, P}, "known_frame");
        known_part.assign(known_frame->data(), known_frame->data() + static_cast<long>(B) * T * P);
      }
      in.known_part = known_part.data();
    }
    for (int b = 0; b < B; ++b)
      if (in.emotion[b] < 0 || in.emotion[b] >= (int)c.emotions.size() || in.identity[b] < 0 ||
          in.identity[b] >= (int)c.identities.size())
        throw py::value_error("style index out of range");
    Arena arena(graph->scratch_bytes(B, T));
    std::vector<Arena> scratch(pool->size());
    for (auto& a : scratch) a.reserve(sizeof(float) * graph->worker_scratch_floats(T));
    ops::OpContext ctx{*pool, scratch};
    F32 out({B, T, c.rep_dim});
    {
      py::gil_scoped_release nogil;
      graph->forward(in, out.mutable_data(), arena, ctx, prec);
    }
    return out;
  }

  // The one offline path (runtime/stream/render_offline.h) over mono 16 kHz speech: the motion
  // `motus render` publishes with these options, as (T, D) representation rows (de-normalised).
  F32 render(F32 audio, std::optional<int> steps, std::optional<float> guidance, const std::string& sampler, const std::string& uncond, int emotion,
             int identity, uint64_t seed, double smooth, const std::string& root, const std::string& precision,
             const std::string& retrieval, std::optional<float> retrieval_strength, const std::string& library,
             const std::vector<std::string>& exclude) {
    if (audio.ndim() != 1) throw py::value_error("audio must be 1-D (mono, 16 kHz)");
    PipelineOptions o;
    o.mode = PipelineMode::kOffline;
    o.threads = static_cast<int>(pool->size());
    o.sampler.kind = parse_sampler(sampler, "sampler");
    o.sampler.steps = steps;        // None: the model's offline default (the Pipeline resolves it)
    o.sampler.guidance = guidance;  // None: the model's
    o.sampler.uncond = parse_uncond(uncond, "uncond");
    o.sampler.precision = ops::parse_precision(precision, "precision");
    o.emotion = emotion;
    o.identity = identity;
    o.seed = seed;
    o.smooth_hz = smooth;
    o.root = parse_root_policy(root);
    // Retrieval as `motus render --retrieval --retrieval-strength --library` makes it (unset: the
    // model's); `exclude` leaves takes of the library out (a cross-validation fold's held-out takes).
    if (!retrieval.empty()) o.sampler.retrieval = parse_retrieval(retrieval, "retrieval");
    if (retrieval_strength) {
      check_retrieval_strength(*retrieval_strength, "retrieval_strength");
      o.sampler.retrieval_strength = *retrieval_strength;
    }
    o.exemplars = make_exemplars(model->config(), false, o.sampler, library, identity, exclude);
    MotionClip clip;
    {
      py::gil_scoped_release nogil;
      clip = render_offline(model, audio.data(), static_cast<size_t>(audio.shape(0)), o);
    }
    const std::vector<float> rep = encode(clip);
    F32 out({static_cast<py::ssize_t>(clip.frames()), static_cast<py::ssize_t>(kRepDim)});
    std::copy(rep.begin(), rep.end(), out.mutable_data());
    return out;
  }

  // Generator::generate over B windows of features (B, T, A) raw; returns (B, T, D) de-normalised.
  F32 generate(F32 features, I32 emotion, I32 identity, py::array_t<uint64_t> seeds, const std::string& kind,
               std::optional<int> steps, std::optional<float> guidance, std::optional<F32> initial_noise, std::optional<F32> known,
               std::optional<py::array_t<uint8_t, py::array::c_style | py::array::forcecast>> known_mask,
               const std::string& precision, const std::string& uncond,
               std::optional<py::array_t<uint8_t, py::array::c_style | py::array::forcecast>> known_parts, bool speech) {
    const ModelConfig& c = model->config();
    if (features.ndim() != 3) throw py::value_error("features must be (B, T, A)");
    const int B = features.shape(0), T = features.shape(1);
    expect_shape(features, {B, T, c.audio_dim}, "features");
    expect_shape(emotion, {B}, "emotion");
    expect_shape(identity, {B}, "identity");
    expect_shape(seeds, {B}, "seeds");
    if (initial_noise) expect_shape(*initial_noise, {B, T, c.rep_dim}, "initial_noise");
    if (known.has_value() != (known_mask.has_value() || known_parts.has_value()))
      throw py::value_error("known and known_mask (or known_parts) go together");
    if (known) {
      expect_shape(*known, {B, T, c.rep_dim}, "known");
      if (known_mask) expect_shape(*known_mask, {B, T}, "known_mask");
      if (known_parts) expect_shape(*known_parts, {B, T, c.n_parts()}, "known_parts");
    }
    if (!gen) gen = std::make_unique<Generator>(*model, *pool, GeneratorOptions{std::max(B, 1), T});
    std::vector<WindowRequest> reqs(B);
    for (int b = 0; b < B; ++b) {
      WindowRequest& r = reqs[b];
      r.features = features.data() + static_cast<long>(b) * T * c.audio_dim;
      r.frames = T;
      r.emotion = emotion.data()[b];
      r.identity = identity.data()[b];
      r.seed = seeds.data()[b];
      if (initial_noise) r.initial_noise = initial_noise->data() + static_cast<long>(b) * T * c.rep_dim;
      if (known) {
        r.known = known->data() + static_cast<long>(b) * T * c.rep_dim;
        if (known_mask) r.known_mask = known_mask->data() + static_cast<long>(b) * T;
        if (known_parts) r.known_parts = known_parts->data() + static_cast<long>(b) * T * c.n_parts();
      }
      r.speech = speech;
    }
    SamplerRequest want{parse_sampler(kind, "kind"), steps, guidance, ops::parse_precision(precision, "precision"),
                        parse_uncond(uncond, "uncond")};
    SamplerSettings s = resolve_sampler(&c, false, want);  // None: the model's offline defaults
    attach_exemplars(s, want, nullptr);                     // no library here: the model's retrieval steps aside
    F32 out({B, T, c.rep_dim});
    std::vector<float*> outs(B);
    for (int b = 0; b < B; ++b) outs[b] = out.mutable_data() + static_cast<long>(b) * T * c.rep_dim;
    {
      py::gil_scoped_release nogil;
      gen->generate_into(reqs, s, outs);
    }
    return out;
  }
};

}  // namespace

PYBIND11_MODULE(motus_engine, m) {
  m.doc() = "motus C++ inference engine (runtime/model/)";
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<ArgumentError>(m, "ArgumentError", PyExc_ValueError);
  m.def("supports_precision", &Generator::supports_precision, py::arg("precision"),
        "whether this CPU runs the precision natively (bf16 needs AVX512_BF16)");
  m.def("cpu_isa", &ops::cpu_isa_summary);
  // runtime/model/sampler_limits.h, for the training side's copy to be checked against.
  m.def("sampler_limits", [] {
    py::dict d;
    d["min_steps"] = kMinSteps;
    d["max_steps"] = kMaxSteps;
    d["max_guidance"] = kMaxGuidance;
    d["fallback_offline_steps"] = kFallbackOfflineSteps;
    d["fallback_live_steps"] = kFallbackLiveSteps;
    d["fallback_guidance"] = kFallbackGuidance;
    d["max_retrieval_strength"] = kMaxRetrievalStrength;
    d["fallback_retrieval_strength"] = kFallbackRetrievalStrength;
    return d;
  });
  m.def("kernel_isa", [] { return std::string(ops::kernel_isa_name(ops::kernel_isa())); });
  py::class_<Engine>(m, "Engine")
      .def(py::init<const std::string&, int>(), py::arg("path"), py::arg("threads") = 1)
      .def("forward", &Engine::forward, py::arg("x_t"), py::arg("t"), py::arg("audio"), py::arg("emotion"),
           py::arg("identity"), py::arg("keep"), py::arg("known") = py::none(), py::arg("known_frame") = py::none(),
           py::arg("precision") = "fp32")
      .def("render", &Engine::render, py::arg("audio"), py::arg("steps") = py::none(), py::arg("guidance") = py::none(),
           py::arg("sampler") = "ddim", py::arg("uncond") = "", py::arg("emotion") = 0, py::arg("identity") = 0,
           py::arg("seed") = 0, py::arg("smooth") = -1.0, py::arg("root") = "pinned", py::arg("precision") = "fp32",
           py::arg("retrieval") = "", py::arg("retrieval_strength") = py::none(), py::arg("library") = "",
           py::arg("exclude") = std::vector<std::string>{},
           "Mono 16 kHz speech -> (T, D) motion through the offline pipeline, as `motus render` makes it "
           "(steps / guidance None = the model's offline defaults, smooth < 0 = the model's)")
      .def("generate", &Engine::generate, py::arg("features"), py::arg("emotion"), py::arg("identity"),
           py::arg("seeds"), py::arg("kind") = "ddim", py::arg("steps") = py::none(), py::arg("guidance") = py::none(),
           py::arg("initial_noise") = py::none(), py::arg("known") = py::none(), py::arg("known_mask") = py::none(),
           py::arg("precision") = "fp32", py::arg("uncond") = "", py::arg("known_parts") = py::none(),
           py::arg("speech") = true)
      .def_property_readonly("threads", [](const Engine& e) { return e.pool->size(); })
      .def_property_readonly("rep_dim", [](const Engine& e) { return e.model->config().rep_dim; })
      .def_property_readonly("audio_dim", [](const Engine& e) { return e.model->config().audio_dim; })
      .def_property_readonly("parameters", [](const Engine& e) { return e.model->parameter_count(); })
      .def("flops_per_forward", [](const Engine& e, int frames) { return e.model->flops_per_forward(frames); })
      .def("alphas_cumprod", [](const Engine& e) {
        auto s = Schedule::cosine(e.model->config().diffusion_steps, e.model->config().cosine_s);
        return s.alphas_cumprod;
      });
  m.def("respaced_timesteps", &respaced_timesteps, py::arg("N"), py::arg("n"));
  m.def("cosine_alphas_cumprod", [](int N, double s) { return Schedule::cosine(N, s).alphas_cumprod; });
  m.def("ddim_step", [](F32 x_t, F32 x0, double ab, double abp) {
    F32 out(std::vector<py::ssize_t>(x_t.shape(), x_t.shape() + x_t.ndim()));
    if (x0.size() != x_t.size()) throw py::value_error("x0 and x_t differ in size");
    ddim_step(x_t.data(), x0.data(), x_t.size(), ab, abp, out.mutable_data());
    return out;
  });
  m.def("ddpm_step", [](F32 x_t, F32 x0, F32 z, double ab, double abp) {
    F32 out(std::vector<py::ssize_t>(x_t.shape(), x_t.shape() + x_t.ndim()));
    if (x0.size() != x_t.size() || z.size() != x_t.size()) throw py::value_error("sizes differ");
    ddpm_step(x_t.data(), x0.data(), z.data(), x_t.size(), ab, abp, out.mutable_data());
    return out;
  });
  m.def("gaussian_noise", [](uint64_t seed, uint64_t stream, long n) {
    F32 out(std::vector<py::ssize_t>{static_cast<py::ssize_t>(n)});
    gaussian_noise(seed, stream, out.mutable_data(), n);
    return out;
  });
}
