// A C++ host that logs with spdlog itself and loads libmotus: the library must leave spdlog's
// default logger alone (spdlog is a shared library, so its default logger is the host's too) and
// send its own lines to motus_log_set's callback only. A live stream's create logs its warm-up
// at debug level, so a line is due to the callback on every run.
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <mutex>
#include <string>
#include <vector>

#include "motus.h"

namespace {

int failures = 0;
#define CHECK(cond)                                                                     \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond);     \
      ++failures;                                                                       \
    }                                                                                   \
  } while (0)

struct Lines {
  std::mutex mu;
  std::vector<std::string> v;
};

void on_log(int, const char* message, void* user) {
  auto* l = static_cast<Lines*>(user);
  std::lock_guard<std::mutex> lock(l->mu);
  l->v.emplace_back(message);
}

bool any_contains(const std::vector<std::string>& lines, const std::string& what) {
  for (const std::string& s : lines)
    if (s.find(what) != std::string::npos) return true;
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string root = argc > 1 ? argv[1] : ".";
  const std::string tiny = root + "/tests/data/stream_tiny_random.safetensors";

  auto ring = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(256);
  auto host = std::make_shared<spdlog::logger>("host", ring);
  host->set_level(spdlog::level::debug);
  spdlog::set_default_logger(host);

  Lines lib;
  CHECK(motus_log_set(on_log, &lib, MOTUS_LOG_DEBUG) == MOTUS_OK);
  motus_model* model = nullptr;
  CHECK(motus_model_load(tiny.c_str(), &model) == MOTUS_OK);
  motus_params p = motus_default_params();
  p.threads = 1;
  p.sampler_steps = 2;
  motus_stream* s = nullptr;
  if (model) CHECK(motus_stream_create(model, &p, &s) == MOTUS_OK);
  spdlog::info("host: after create");
  motus_stream_free(s);
  motus_model_free(model);

  CHECK(spdlog::default_logger().get() == host.get());
  const std::vector<std::string> mine = ring->last_formatted();
  CHECK(any_contains(mine, "host: after create"));
  CHECK(!any_contains(mine, "live:"));  // none of the library's lines
  {
    std::lock_guard<std::mutex> lock(lib.mu);
    CHECK(any_contains(lib.v, "live: warm-up windows"));
    CHECK(!any_contains(lib.v, "host:"));
  }
  if (failures) std::fprintf(stderr, "plugin spdlog host: %d failures\n", failures);
  else std::printf("plugin spdlog host: the host's default logger kept, the library's lines on its callback\n");
  return failures ? 1 : 0;
}
