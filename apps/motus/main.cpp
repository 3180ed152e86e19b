// motus: speech in, 3D gestures out. The CLI is thin: each subcommand lives in its own
// cmd_*.cpp and calls the runtime's public API.
#include "checks.h"
#include "cli.h"
#include "flag_names.h"
#include "progress.h"
#include "runtime/error.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <map>
#include <string_view>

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

const char* version_string() { return "motus " MOTUS_VERSION; }

}  // namespace motus::cli

namespace {

size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
      diag = up;
    }
  }
  return row[b.size()];
}

// The first argument that is not a global option: where the subcommand should be.
int command_index(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view s = argv[i];
    if (s == "-v" || s == "--verbose" || s.rfind("--progress=", 0) == 0) continue;
    if (s == "--progress") {
      ++i;  // its value
      continue;
    }
    return i;
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace motus::cli;
  CLI::App app{"motus: real-time speech-to-gesture runtime", "motus"};
  app.require_subcommand(1);
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "Log debug detail");
  std::string progress = "auto";
  app.add_option("--progress", progress,
                 "Progress lines on stderr for long work: auto (after the first 2 s), always, never")
      ->check(CLI::IsMember({"auto", "always", "never"}))
      ->capture_default_str();

  app.set_version_flag("--version", version_string());
  // `motus render ... -v` and `motus live ... --progress never` as well as before the subcommand.
  app.fallthrough();
  app.footer("Run `motus help COMMAND` or `motus COMMAND --help` for a command's options.");

  auto& cmds = registry();
  std::sort(cmds.begin(), cmds.end(), [](auto& a, auto& b) { return a.name < b.name; });
  std::map<CLI::App*, std::function<int()>> runners;
  for (auto& c : cmds) {
    CLI::App* sub = app.add_subcommand(c.name);
    runners[sub] = c.setup(*sub);
  }

  if (argc == 1) {  // no command at all: the list of commands, as `motus help` prints it
    std::fprintf(stderr, "%s", app.help().c_str());
    return kUsage;
  }
  // `motus help [COMMAND]`, and a did-you-mean for a mistyped command, before CLI11 would only
  // say that a subcommand is required.
  if (const int ci = command_index(argc, argv); ci > 0 && argv[ci][0] != '-') {
    const std::string word = argv[ci];
    if (word == "help") {
      if (ci + 1 < argc) {
        for (const auto& c : cmds)
          if (c.name == argv[ci + 1]) {
            std::printf("%s", app.get_subcommand(c.name)->help().c_str());
            return kOk;
          }
        std::fprintf(stderr, "motus help: error: no command '%s' (run `motus help` for the list)\n", argv[ci + 1]);
        return kUsage;
      }
      std::printf("%s", app.help().c_str());
      return kOk;
    }
    bool known = false;
    const Registered* best = nullptr;
    size_t best_d = 0;
    for (const auto& c : cmds) {
      known |= c.name == word;
      const size_t d = edit_distance(word, c.name);
      if (!best || d < best_d) best = &c, best_d = d;
    }
    if (!known) {
      std::string hint;
      if (best && best_d <= std::max<size_t>(2, word.size() / 3)) hint = " (did you mean '" + best->name + "'?)";
      std::fprintf(stderr, "motus: error: unknown command '%s'%s; run `motus help` for the list\n", word.c_str(),
                   hint.c_str());
      return kUsage;
    }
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
  set_progress_mode(progress == "always" ? ProgressMode::kAlways
                    : progress == "never" ? ProgressMode::kNever
                                          : ProgressMode::kAuto);
  for (auto& [sub, run] : runners) {
    if (!sub->parsed()) continue;
    try {
      return run();
    } catch (const UsageError& e) {
      std::fprintf(stderr, "motus %s: error: %s\n", sub->get_name().c_str(), e.what());
      return kUsage;
    } catch (const motus::ArgumentError& e) {
      std::fprintf(stderr, "motus %s: error: %s\n", sub->get_name().c_str(), e.message(flag_for(e.param)).c_str());
      return kBadInput;
    } catch (const motus::UserError& e) {
      std::fprintf(stderr, "motus %s: error: %s\n", sub->get_name().c_str(), e.what());
      return kBadInput;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "motus %s: error: %s\n", sub->get_name().c_str(), e.what());
      return kRuntime;
    }
  }
  return kUsage;
}
