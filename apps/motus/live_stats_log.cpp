#include "live_stats_log.h"

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#include <psapi.h>
#else
#include <unistd.h>
#endif

#include <nlohmann/json.hpp>

#include "runtime/error.h"

namespace motus::cli {

double resident_mb() {
#ifdef _WIN32
  PROCESS_MEMORY_COUNTERS pmc{};
  if (!GetProcessMemoryInfo(GetCurrentProcess(), &pmc, sizeof pmc)) return 0;
  return static_cast<double>(pmc.WorkingSetSize) / (1 << 20);
#else
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0;
  long pages_total = 0, pages_resident = 0;
  const int n = std::fscanf(f, "%ld %ld", &pages_total, &pages_resident);
  std::fclose(f);
  return n == 2 ? static_cast<double>(pages_resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1 << 20) : 0;
#endif
}

LiveStatsLog::LiveStatsLog(const std::string& path, double every_s) : path_(path), every_(every_s) {
  f_ = std::fopen(path.c_str(), "w");
  if (!f_) throw InputError(path, "cannot open for writing");
}

LiveStatsLog::~LiveStatsLog() {
  if (f_) std::fclose(f_);
}

void LiveStatsLog::on_pose(const TimedPose& tp) {
  std::lock_guard<std::mutex> lock(mu_);
  interval_.add(tp.publish_time - tp.capture_time);
}

void LiveStatsLog::maybe_write(const Pipeline& p, double now) {
  if (t_start_ < 0) t_start_ = t_last_ = now;
  if (now - t_last_ >= every_) write_line(p, now);
}

void LiveStatsLog::write_final(const Pipeline& p, double now) {
  if (t_start_ < 0) t_start_ = t_last_ = now;
  write_line(p, now);
}

void LiveStatsLog::write_line(const Pipeline& p, double now) {
  LatencySummary lat;
  {
    std::lock_guard<std::mutex> lock(mu_);
    lat = interval_.summary();
    interval_.reset();
  }
  const PipelineStats st = p.stats();
  nlohmann::ordered_json j;
  j["t_s"] = now - t_start_;
  j["interval_s"] = now - t_last_;
  j["latency_ms"] = {{"p50", lat.p50_ms}, {"p95", lat.p95_ms}, {"max", lat.max_ms}, {"poses", lat.samples}};
  j["frames"] = st.frames;
  j["deadline_misses"] = st.deadline_misses;
  j["hold_frames"] = st.hold_frames;
  j["playout_ms"] = st.playout_delay * 1e3;
  j["audio_dropped"] = st.audio_dropped;
  j["rss_mb"] = resident_mb();
  const std::string line = j.dump() + "\n";
  if (std::fputs(line.c_str(), f_) < 0 || std::fflush(f_) != 0) throw InputError(path_, "write failed");
  t_last_ = now;
}

}  // namespace motus::cli
