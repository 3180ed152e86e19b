#include "checks.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "runtime/error.h"

namespace fs = std::filesystem;

namespace motus::cli {

namespace {
std::string folder_of(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

void check_writable_folder(const std::string& folder, const std::string& path, const std::string& option) {
  std::error_code ec;
  const auto st = fs::status(folder, ec);
  const std::string who = option + " " + path;
  if (ec || !fs::exists(st)) throw InputError(who, "folder '" + folder + "' does not exist");
  if (!fs::is_directory(st)) throw InputError(who, "'" + folder + "' is not a folder");
  if (::access(folder.c_str(), W_OK) != 0) throw InputError(who, "folder '" + folder + "' is not writable");
}
}  // namespace

void check_output_file(const std::string& path, const std::string& option) {
  if (path.empty()) return;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(option + " " + path, "is a folder, not a file");
  check_writable_folder(folder_of(path), path, option);
}

void check_output_dir(const std::string& path, const std::string& option) {
  if (path.empty()) return;
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (!ec && fs::exists(st)) {
    if (!fs::is_directory(st)) throw InputError(option + " " + path, "exists and is not a folder");
    if (::access(path.c_str(), W_OK) != 0) throw InputError(option + " " + path, "folder is not writable");
    return;
  }
  // Missing: created later (with its parents); the nearest existing ancestor must be writable.
  fs::path p = fs::path(path).parent_path();
  while (!p.empty() && !fs::exists(p, ec)) p = p.parent_path();
  check_writable_folder(p.empty() ? "." : p.string(), path, option);
}

void check_input_file(const std::string& path, const std::string& what) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError(path, what + " not found");
  if (fs::is_directory(st)) throw InputError(path, "is a folder, not " + what);
  if (!fs::is_regular_file(st)) throw InputError(path, "not a regular file");
  if (fs::file_size(path, ec) == 0) throw InputError(path, "empty file (0 bytes)");
  if (::access(path.c_str(), R_OK) != 0) throw InputError(path, "not readable (permissions)");
}

void check_range(double v, double lo, double hi, const std::string& option) {
  if (std::isfinite(v) && v >= lo && v <= hi) return;
  char buf[128];
  std::snprintf(buf, sizeof buf, "%g is outside %g..%g", v, lo, hi);
  throw InputError(option, buf);
}

void check_int_range(long v, long lo, long hi, const std::string& option) {
  if (v >= lo && v <= hi) return;
  throw InputError(option, std::to_string(v) + " is outside " + std::to_string(lo) + ".." + std::to_string(hi));
}

}  // namespace motus::cli
