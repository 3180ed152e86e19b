#include "progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace motus::cli {

namespace {
ProgressMode g_mode = ProgressMode::kAuto;
}

void set_progress_mode(ProgressMode m) { g_mode = m; }

ProgressLine::ProgressLine(std::string what, double total, std::string unit, double quiet_seconds)
    : what_(std::move(what)), unit_(std::move(unit)), total_(total), quiet_(quiet_seconds),
      start_(std::chrono::steady_clock::now()), last_(start_), tty_(::isatty(2) != 0) {}

ProgressLine::~ProgressLine() { finish(); }

void ProgressLine::update(double done) {
  if (finished_ || !(total_ > 0) || g_mode == ProgressMode::kNever) return;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  if (g_mode == ProgressMode::kAuto && elapsed < quiet_) return;
  const double since = std::chrono::duration<double>(now - last_).count();
  if (drawn_ && since < (tty_ ? 0.25 : 10.0)) return;
  last_ = now;
  draw(done, false);
}

void ProgressLine::finish() {
  if (finished_) return;
  finished_ = true;
  if (drawn_ && tty_) std::fputc('\n', stderr);
}

void ProgressLine::draw(double done, bool) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double frac = std::clamp(done / total_, 0.0, 1.0);
  char eta[48] = "";
  if (frac > 0.02 && elapsed >= 1.0) std::snprintf(eta, sizeof eta, ", ~%.0f s left", elapsed * (1 - frac) / frac);
  std::fprintf(stderr, "%s%s %.0f %% (%.*f of %.*f %s)%s%s", tty_ ? "\r" : "", what_.c_str(), frac * 100,
               unit_ == "s" ? 1 : 0, done, unit_ == "s" ? 1 : 0, total_, unit_.c_str(), eta, tty_ ? "   " : "\n");
  std::fflush(stderr);
  drawn_ = true;
}

}  // namespace motus::cli
