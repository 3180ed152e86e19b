#include "cli.h"

#include <cstdio>

namespace {
motus::cli::Command version_cmd("version", [](CLI::App& app) {
  app.description("Print the motus version");
  return []() {
    std::printf("%s\n", motus::cli::version_string());
    return 0;
  };
});
}  // namespace
