// Errors inside the runtime are exceptions carrying one line for the user; the C ABI, the Python
// bindings and the CLI catch them at the edge. A UserError is the user's to fix (CLI exit 1):
// either InputError, a file or its data is at fault, or ArgumentError, a parameter is.
// RuntimeError means the machine or environment is at fault (exit 3).
#pragma once
#include <stdexcept>
#include <string>

namespace motus {

struct UserError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct InputError : UserError {
  // `source` is the file (or "stdin", "device 3", ...); `problem` says what is wrong with it.
  InputError(const std::string& source, const std::string& problem)
      : UserError(source.empty() ? problem : source + ": " + problem) {}
};

// A parameter's value is refused. The runtime names it by its own name (`param`: "precision",
// "emotion", "vmc", "extend", ...) and never by a front end's spelling; each front end says it in
// its own words through message(): the CLI names its flag (apps/motus/flag_names.cpp), the C API
// its function and field, Python its keyword. The message reads prefix + name + suffix, so the
// name can sit anywhere in it ("clip.bvh: " + "fill" + " 2-2.01 is shorter than one frame").
struct ArgumentError : UserError {
  ArgumentError(const std::string& param, const std::string& suffix, const std::string& prefix = {})
      : UserError(prefix + param + suffix), param(param), prefix(prefix), suffix(suffix) {}
  std::string message(const std::string& name) const { return prefix + name + suffix; }
  std::string param, prefix, suffix;
};

struct RuntimeError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace motus
