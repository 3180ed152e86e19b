// `motus bench <subject>`: subjects (features, model, render, ...) register through BenchSubject.
#include "cli.h"

#include <sched.h>

#include <algorithm>
#include <map>
#include <memory>

namespace {
motus::cli::Command bench_cmd("bench", [](CLI::App& app) {
  app.description("Benchmarks, reported as ratios against a baseline run side by side");
  app.require_subcommand(1);
  auto& subjects = motus::cli::bench_registry();
  std::sort(subjects.begin(), subjects.end(), [](auto& a, auto& b) { return a.name < b.name; });
  auto runners = std::make_shared<std::map<CLI::App*, std::function<int()>>>();
  for (auto& s : subjects) {
    CLI::App* sub = app.add_subcommand(s.name);
    (*runners)[sub] = s.setup(*sub);
  }
  return [runners]() {
    for (auto& [sub, run] : *runners)
      if (sub->parsed()) return run();
    return static_cast<int>(motus::cli::kUsage);
  };
});
}  // namespace

namespace motus::cli {

bool pin_to_one_core() {
  cpu_set_t set;
  CPU_ZERO(&set);
  const int cpu = sched_getcpu();
  CPU_SET(cpu >= 0 ? cpu : 0, &set);
  return sched_setaffinity(0, sizeof set, &set) == 0;
}

const char* pin_note(bool pinned) { return pinned ? "pinned to one core" : "NOT pinned (sched_setaffinity failed)"; }

}  // namespace motus::cli
