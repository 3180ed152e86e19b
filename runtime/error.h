// Errors inside the runtime are exceptions carrying one line for the user; the C ABI and the
// CLI catch them at the edge. InputError means the user's file or data is at fault (exit 1),
// RuntimeError means the machine or environment is (exit 3).
#pragma once
#include <stdexcept>
#include <string>

namespace motus {

struct InputError : std::runtime_error {
  // `source` is the file (or "stdin", "device 3", ...); `problem` says what is wrong with it.
  InputError(const std::string& source, const std::string& problem)
      : std::runtime_error(source.empty() ? problem : source + ": " + problem) {}
};

struct RuntimeError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace motus
