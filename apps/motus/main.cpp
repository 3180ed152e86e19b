// motus: speech in, 3D gestures out. The CLI is thin: each subcommand lives in its own
// cmd_*.cpp and calls the runtime's public API.
#include "cli.h"
#include "runtime/error.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <map>

namespace motus::cli {
std::vector<Registered>& registry() {
  static std::vector<Registered> r;
  return r;
}
Command::Command(std::string name, Setup setup) { registry().push_back({std::move(name), std::move(setup)}); }
std::vector<Registered>& bench_registry() {
  static std::vector<Registered> r;
  return r;
}
BenchSubject::BenchSubject(std::string name, Command::Setup setup) {
  bench_registry().push_back({std::move(name), std::move(setup)});
}
}  // namespace motus::cli

int main(int argc, char** argv) {
  using namespace motus::cli;
  CLI::App app{"motus: real-time speech-to-gesture runtime"};
  app.require_subcommand(1);
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "Log debug detail");

  auto& cmds = registry();
  std::sort(cmds.begin(), cmds.end(), [](auto& a, auto& b) { return a.name < b.name; });
  std::map<CLI::App*, std::function<int()>> runners;
  for (auto& c : cmds) {
    CLI::App* sub = app.add_subcommand(c.name);
    runners[sub] = c.setup(*sub);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? kOk : kUsage;
  }
  // Logs go to stderr so that stdout carries only results (summary lines, JSON) for scripts.
  spdlog::set_default_logger(spdlog::stderr_color_mt("motus"));
  spdlog::set_level(verbose ? spdlog::level::debug : spdlog::level::info);
  spdlog::set_pattern("%^%l%$: %v");
  for (auto& [sub, run] : runners) {
    if (!sub->parsed()) continue;
    try {
      return run();
    } catch (const motus::InputError& e) {
      std::fprintf(stderr, "motus %s: error: %s\n", sub->get_name().c_str(), e.what());
      return kBadInput;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "motus %s: error: %s\n", sub->get_name().c_str(), e.what());
      return kRuntime;
    }
  }
  return kUsage;
}
