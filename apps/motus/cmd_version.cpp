#include "cli.h"

#include <cstdio>

namespace {
motus::cli::Command version_cmd("version", [](CLI::App& app) {
  app.description("Print the motus version");
  return []() {
    std::printf("motus 0.1.0\n");
    return 0;
  };
});
}  // namespace
