// Checks the CLI runs on every option, input and output path before any heavy work starts
// (model, audio, rendering), so a mistake costs a second, not a 10-minute run. Each throws
// InputError (exit 1) naming the file or option and the problem in one line; UsageError is a
// command line that cannot mean anything (exit 2).
#pragma once
#include <stdexcept>
#include <string>

namespace motus::cli {

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A file that will be written: not a directory, in a folder that exists and is writable.
// Empty = not requested (no check).
void check_output_file(const std::string& path, const std::string& option);
// A folder that will be created if missing (frames): its parent must exist and be writable.
void check_output_dir(const std::string& path, const std::string& option);
// A file that will be read: exists, is a regular file, is not empty.
void check_input_file(const std::string& path, const std::string& what);
// lo <= v <= hi (and finite), else "--option: V is outside LO..HI".
void check_range(double v, double lo, double hi, const std::string& option);
void check_int_range(long v, long lo, long hi, const std::string& option);

}  // namespace motus::cli
