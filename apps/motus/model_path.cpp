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
}  // namespace

std::string resolve_model_path(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv("MOTUS_MODEL"); env && *env) {
    if (!fs::exists(env)) throw InputError(env, "model file not found (from $MOTUS_MODEL)");
    return env;
  }
  std::vector<fs::path> candidates;
  if (const fs::path dir = executable_dir(); !dir.empty()) {
    candidates.push_back(dir / "../../assets/models/default.safetensors");     // build/bin/motus
    candidates.push_back(dir / "../share/motus/models/default.safetensors");  // <prefix>/bin/motus
#ifdef _WIN32
    candidates.push_back(dir / "share/motus/models/default.safetensors");  // the unzipped folder
#endif
  }
  candidates.push_back("assets/models/default.safetensors");
  std::string tried;
  for (const fs::path& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return fs::weakly_canonical(c, ec).string();
    tried += (tried.empty() ? "" : ", ") + c.lexically_normal().string();
  }
  throw InputError("--model", "not given, and no default model found (looked in " + tried +
                                  "; set $MOTUS_MODEL or pass --model)");
}

}  // namespace motus::cli
