#include "flag_names.h"

#include <map>

namespace motus::cli {

std::string flag_for(const std::string& param) {
  // Only parameters a command hands to the runtime unchecked; those the CLI checks first
  // (--steps, --guidance, --smooth, ...) never come back as a runtime error.
  static const std::map<std::string, std::string> flags = {
      {"background", "--background"}, {"emotion", "--emotion"},     {"extend", "--extend"},
      {"exclude", "--exclude"},       {"fill", "--fill"},           {"frames_dir", "--frames-dir"},
      {"identity", "--identity"},     {"include_licence", "--include-licence"}, {"library", "--library"},
      {"missing_parts", "--missing-parts"}, {"precision", "--precision"}, {"root", "--root"},
      {"size", "--size"},             {"vmc", "--vmc"},             {"vmc_rate", "--vmc-rate"},
  };
  const auto it = flags.find(param);
  return it == flags.end() ? param : it->second;
}

}  // namespace motus::cli
