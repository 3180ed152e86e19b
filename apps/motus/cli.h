// Subcommand registry for the motus CLI. Each cmd_*.cpp defines a static Command that adds
// its CLI11 subcommand and returns the exit code through `run`. Exit codes: 0 ok, 1 bad input
// (file missing or malformed), 2 usage error, 3 runtime failure (device, model, I/O).
#pragma once
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace motus::cli {

enum Exit : int { kOk = 0, kBadInput = 1, kUsage = 2, kRuntime = 3 };

struct Command {
  // Adds the subcommand and its options to `app`; returns the callback run when it is chosen.
  using Setup = std::function<std::function<int()>(CLI::App& app)>;
  Command(std::string name, Setup setup);
};

struct Registered {
  std::string name;
  Command::Setup setup;
};
std::vector<Registered>& registry();

// `motus bench <subject>`: each benchmark subject registers here the same way (cmd_bench.cpp
// owns the `bench` command itself).
struct BenchSubject {
  BenchSubject(std::string name, Command::Setup setup);
};
std::vector<Registered>& bench_registry();
// Pins the calling thread to the CPU it is on, so a subject's figure is a one-core figure; false
// where the kernel refuses. pin_note says which, for the subject's header line.
bool pin_to_one_core();
const char* pin_note(bool pinned);

// "motus 0.4.0": `motus version` and `motus --version`.
const char* version_string();

}  // namespace motus::cli
