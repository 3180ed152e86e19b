// The runtime's logger. Runtime code logs through motus::logger(), never spdlog's free functions,
// so that each front end picks where its lines go: the CLI leaves it on spdlog's default logger
// (its stderr format), libmotus installs a logger of its own routed to motus_log_set and leaves
// spdlog's default alone (spdlog is a shared library: its default logger is the host's too).
#pragma once
#include <memory>

#include <spdlog/logger.h>

namespace motus {

// The installed logger, else spdlog's default one.
spdlog::logger& logger();
// Install before the runtime starts threads (a logger in use is never replaced under them); the
// runtime keeps a reference. nullptr goes back to spdlog's default logger.
void set_logger(std::shared_ptr<spdlog::logger> logger);

}  // namespace motus
