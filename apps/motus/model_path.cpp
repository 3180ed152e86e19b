#include "model_path.h"

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "runtime/error.h"

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#endif

namespace fs = std::filesystem;

namespace motus::cli {

namespace {
fs::path executable_dir() {
#ifdef _WIN32
  std::wstring buf(32768, L'\0');
  const DWORD n = GetModuleFileNameW(nullptr, buf.data(), static_cast<DWORD>(buf.size()));
  if (n == 0 || n >= buf.size()) return fs::path();
  buf.resize(n);
  return fs::path(buf).parent_path();
#endif
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

// `given`, else $`env`, else `rel` under the build tree's assets/ or an install's share/motus/.
std::string resolve_asset(const std::string& given, const char* env_name, const std::string& rel, const char* what,
                          const char* option) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv(env_name); env && *env) {
    if (!fs::exists(env)) throw InputError(env, std::string(what) + " file not found (from $" + env_name + ")");
    return env;
  }
  std::vector<fs::path> candidates;
  if (const fs::path dir = executable_dir(); !dir.empty()) {
    candidates.push_back(dir / "../../assets" / rel);     // build/bin/motus
    candidates.push_back(dir / "../share/motus" / rel);  // <prefix>/bin/motus
#ifdef _WIN32
    candidates.push_back(dir / "share/motus" / rel);  // the unzipped folder
#endif
  }
  candidates.push_back(fs::path("assets") / rel);
  std::string tried;
  for (const fs::path& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return fs::weakly_canonical(c, ec).string();
    tried += (tried.empty() ? "" : ", ") + c.lexically_normal().string();
  }
  throw InputError(option, std::string("not given, and no default ") + what + " found (looked in " + tried + "; set $" +
                               env_name + " or pass " + option + ")");
}
}  // namespace

std::string resolve_model_path(const std::string& given) {
  return resolve_asset(given, "MOTUS_MODEL", "models/default.safetensors", "model", "--model");
}

std::string resolve_library_path(const std::string& given, bool required) {
  try {
    return resolve_asset(given, "MOTUS_LIBRARY", "library/beat2.safetensors", "library", "--library");
  } catch (const InputError&) {
    if (required || !given.empty()) throw;
    return "";  // the model's default retrieval: make_exemplars says why it is off
  }
}

}  // namespace motus::cli
