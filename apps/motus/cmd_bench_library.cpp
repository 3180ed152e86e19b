// `motus bench library --library F`: one k-nearest-window query (32 frames, k = 8) over the whole
// library on one core, the runtime's search (a matrix product per take, runtime/retrieval/
// window_search.h) against a direct loop over the same distance as the baseline, side by side,
// and the share of the 2 ms a live window may spend on retrieval (issue 32). Queries are windows
// of the library's own takes with that take excluded, as a cross-validation fold would ask.
#include "cli.h"
#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/model/ops.h"
#include "runtime/retrieval/library.h"
#include "runtime/retrieval/motion_descriptor.h"


#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

namespace {

struct Params {
  std::string library = std::string(MOTUS_SOURCE_DIR) + "/assets/library/beat2.safetensors";
  int window = 32, k = 8, queries = 200;
};

// The baseline: the same sampled distance, window by window, no matrix product.
std::vector<motus::WindowMatch> direct_search(const motus::Library& lib, const motus::WindowQuery& q) {
  const motus::DescriptorIndex& ix = lib.index(q.on);
  const std::vector<int> offs = motus::sampled_offsets(q.frames, ix.first_usable);
  std::vector<motus::WindowMatch> all;
  for (const auto& r : ix.ranges) {
    if (std::find(q.exclude.begin(), q.exclude.end(), r.take) != q.exclude.end()) continue;
    for (int s = 0; s + q.frames <= r.frames; ++s) {
      double d = 0;
      for (int o : offs)
        for (int c = 0; c < ix.dim; ++c) {
          const double e = q.descriptors[o * ix.dim + c] / ix.scale[c] - ix.scaled[(r.row + s + o) * ix.dim + c];
          d += e * e;
        }
      all.push_back({r.take, s, static_cast<float>(d)});
    }
  }
  const size_t k = std::min<size_t>(q.k, all.size());
  std::partial_sort(all.begin(), all.begin() + k, all.end(),
                    [](const auto& a, const auto& b) { return a.distance < b.distance; });
  all.resize(k);
  return all;
}

int run(const Params& p) {
  const bool pinned = motus::cli::pin_to_one_core();
  motus::ops::init_blas();  // one thread: the figure is a one-core figure
  const auto lib = motus::Library::load(p.library);
  std::vector<int> eligible;
  for (int i = 0; i < static_cast<int>(lib->takes().size()); ++i)
    if (lib->takes()[i].frames >= p.window) eligible.push_back(i);
  if (eligible.empty()) throw motus::InputError(p.library, "no take is as long as the window");

  // Query windows: fixed seed, so two runs ask the same questions.
  std::mt19937 rng(7);
  struct Q {
    std::vector<float> desc;
    int take;
  };
  std::vector<Q> qs;
  std::vector<std::vector<float>> reps;
  for (int i = 0; i < p.queries; ++i) {
    const int take = eligible[rng() % eligible.size()];
    const int start = static_cast<int>(rng() % (lib->takes()[take].frames - p.window + 1));
    auto m = lib->motion(take);
    reps.emplace_back(m.begin() + static_cast<size_t>(start) * motus::kRepDim,
                      m.begin() + static_cast<size_t>(start + p.window) * motus::kRepDim);
    qs.push_back({motus::motion_descriptors(reps.back().data(), p.window, motus::kFeatureFps), take});
  }
  auto query = [&](const Q& q) {
    motus::WindowQuery w;
    w.descriptors = q.desc.data();
    w.frames = p.window;
    w.k = p.k;
    w.exclude = lib->takes_named(lib->takes()[q.take].group);
    return w;
  };
  // This thread's CPU time, not wall time: on a machine shared with other work a query's cost on
  // one core is what it would take alone (wall time counts the other processes' turns too).
  auto cpu_seconds = [] { return motus::thread_cpu_seconds(); };
  auto time_it = [&](auto&& fn) {
    const double t0 = cpu_seconds();
    for (const Q& q : qs) fn(q);
    return (cpu_seconds() - t0) / qs.size() * 1e6;  // CPU us per query
  };
  int agree = 0;
  for (const Q& q : qs) {
    const auto a = lib->search(query(q)), b = direct_search(*lib, query(q));
    // The same window, or a tie within float rounding (the product form sums in another order).
    agree += !a.empty() && !b.empty() &&
             ((a[0].take == b[0].take && a[0].start == b[0].start) ||
              std::fabs(a[0].distance - b[0].distance) <= 1e-3f * (1.0f + b[0].distance));
  }
  const double t_desc = time_it([&](const Q& q) {
    const auto d = motus::motion_descriptors(reps[&q - qs.data()].data(), p.window, motus::kFeatureFps);
    (void)d;
  });
  const double t_direct = time_it([&](const Q& q) { direct_search(*lib, query(q)); });
  const double t_search = time_it([&](const Q& q) { lib->search(query(q)); });
  const double t_distinct = time_it([&](const Q& q) {
    auto w = query(q);
    w.min_gap = p.window / 2;
    lib->search(w);
  });
  const std::string speaker = lib->takes()[eligible[0]].speaker;
  const double t_speaker = time_it([&](const Q& q) {
    auto w = query(q);
    w.speaker = speaker;
    lib->search(w);
  });
  std::printf("bench library: %s, %lld frames in %zu takes, %d queries of %d frames, k = %d, %s\n", p.library.c_str(),
              static_cast<long long>(lib->frames()), lib->takes().size(), p.queries, p.window, p.k,
              motus::cli::pin_note(pinned));
  std::printf("  %-40s %9.1f CPU us/query  (baseline)\n", "direct loop, same distance", t_direct);
  std::printf("  %-40s %9.1f CPU us/query  (%.3f of baseline)\n", "search, whole library", t_search, t_search / t_direct);
  std::printf("  %-40s %9.1f CPU us/query  (%.3f of baseline)\n", ("search, speaker " + speaker).c_str(), t_speaker,
              t_speaker / t_direct);
  std::printf("  %-40s %9.1f CPU us/query  (%.3f of baseline)\n",
              ("search, k distinct (min gap " + std::to_string(p.window / 2) + ")").c_str(), t_distinct,
              t_distinct / t_direct);
  std::printf("  %-40s %9.1f CPU us/query\n", "query descriptors (FK of the window)", t_desc);
  std::printf("  %-40s %9.3f of the 2 ms live retrieval budget\n", "descriptors + whole-library search",
              (t_desc + t_search) / 2000.0);
  std::printf("  %-40s %6d / %d\n", "nearest window agrees with the baseline", agree, p.queries);
  return agree == p.queries ? motus::cli::kOk : motus::cli::kRuntime;
}

motus::cli::BenchSubject bench_library("library", [](CLI::App& app) {
  auto p = std::make_shared<Params>();
  app.description("Window search over the motion library (us per query, one core) against a direct loop");
  app.add_option("--library", p->library, "Library file")->capture_default_str();
  app.add_option("--window", p->window, "Query window (frames)")->capture_default_str()->check(CLI::Range(2, 600));
  app.add_option("--k", p->k, "Windows returned per query")->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--queries", p->queries, "Queries timed")->capture_default_str()->check(CLI::Range(1, 100000));
  return [p]() { return run(*p); };
});

}  // namespace
