#include "apps/batch/batch_run.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <new>
#include <thread>

#ifdef _WIN32
#include <process.h>
#include <windows.h>
#else
#include <fcntl.h>
#include <unistd.h>
#endif

#include <nlohmann/json.hpp>

#include "runtime/error.h"
#include "runtime/model/model.h"
#include "runtime/io/audio_io.h"
#include "runtime/stream/features.h"

namespace fs = std::filesystem;

namespace motus::batch {

namespace {

std::string default_worker() {
#ifdef _WIN32
  char host[MAX_COMPUTERNAME_LENGTH + 1] = "localhost";
  DWORD n = sizeof host;
  GetComputerNameA(host, &n);
  return std::string(host) + ":" + std::to_string(_getpid());
#else
  char host[256] = "localhost";
  ::gethostname(host, sizeof host - 1);
  return std::string(host) + ":" + std::to_string(::getpid());
#endif
}

// Appends one line in one write: with O_APPEND, lines from concurrent workers (threads, or
// processes on one file system) never interleave.
void append_line(const fs::path& path, const std::string& line) {
#ifdef _WIN32
  if (std::FILE* f = _wfopen(path.c_str(), L"ab")) {
    std::fwrite(line.data(), 1, line.size(), f);
    std::fclose(f);
  }
#else
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return;
  [[maybe_unused]] const ssize_t n = ::write(fd, line.data(), line.size());
  ::close(fd);
#endif
}

RenderSettings settings_for(const BatchItem& it, const BatchOptions& o) {
  RenderSettings s = o.defaults;
  if (it.emotion) s.emotion = *it.emotion;
  if (it.identity) s.identity = *it.identity;
  if (it.seed) s.seed = *it.seed;
  if (it.steps) s.steps = *it.steps;
  if (it.guidance) s.guidance = *it.guidance;
  if (it.smooth) s.smooth_hz = *it.smooth;
  return s;
}

}  // namespace

std::vector<std::string> item_outputs(const BatchItem& item, const BatchOptions& o) {
  std::vector<std::string> paths;
  for (const std::string& kind : item.outputs.empty() ? o.outputs : item.outputs)
    paths.push_back((fs::path(o.out_dir) / (item.id + "." + kind)).string());
  return paths;
}

ItemResult run_item(const std::shared_ptr<const Model>& model, const BatchItem& item, const BatchOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  ItemResult r;
  r.id = item.id;
  r.audio = item.audio;
  r.line = item.line;
  auto done = [&](ItemResult::Status st) {
    r.status = st;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  };
  if (!item.error.empty()) {
    r.error = item.error;
    return done(ItemResult::kFailed);
  }
  std::vector<std::string> tmps;
  try {
    const std::vector<std::string> outs = item_outputs(item, o);
    if (std::all_of(outs.begin(), outs.end(), [](const std::string& p) { return fs::exists(p); }))
      return done(ItemResult::kSkipped);
    const RenderSettings s = settings_for(item, o);
    check_settings(*model, s);  // a bad style costs nothing
    const std::string avatar = item.avatar.empty() ? o.avatar : item.avatar;
    if (!avatar.empty() && std::any_of(outs.begin(), outs.end(), [](const std::string& p) { return p.ends_with(".mp4"); }) &&
        !fs::is_regular_file(avatar))
      throw InputError(avatar, "avatar file not found");
    const std::vector<float> pcm = load_audio_16k(item.audio);
    if (pcm.empty()) throw InputError(item.audio, "has no samples");
    r.audio_seconds = static_cast<double>(pcm.size()) / kAudioRate;
    const RenderedMotion m = render_speech(model, pcm, s);
    for (const std::string& out : outs) {
      if (fs::exists(out)) continue;  // done by an earlier, interrupted run
      const std::string tmp = temp_path_for(out);
      tmps.push_back(tmp);
      if (out.ends_with(".bvh")) write_bvh_file(m.clip, tmp);
      else if (out.ends_with(".npz")) write_npz_file(m.clip, m.faces, tmp);
      else write_video_file(m.clip, m.faces, VideoSpec{avatar, o.width, o.height, item.audio}, tmp);
      if (commit_file(tmp, out)) r.written.push_back(out);
    }
    return done(ItemResult::kRendered);
  } catch (const std::bad_alloc&) {
    r.error = item.audio + ": out of memory";
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  for (const std::string& t : tmps) {
    std::error_code ec;
    fs::remove(t, ec);
  }
  return done(ItemResult::kFailed);
}

void journal(const ItemResult& r, const BatchOptions& o) {
  try {
    const fs::path dir = fs::path(o.out_dir) / ".motus-batch";
    fs::create_directories(dir);
    nlohmann::json j{{"id", r.id},
                     {"status", r.status == ItemResult::kRendered ? "rendered" : r.status == ItemResult::kSkipped ? "skipped" : "failed"},
                     {"written", r.written},
                     {"worker", o.worker.empty() ? default_worker() : o.worker},
                     {"seconds", r.seconds}};
    if (!r.error.empty()) j["error"] = r.error;
    append_line(dir / "journal.jsonl", j.dump() + "\n");
  } catch (...) {
    // The journal is a record, never a reason to fail an item.
  }
}

void write_failures(const std::vector<ItemResult>& results, const std::string& out_dir) {
  const std::string path = (fs::path(out_dir) / "failures.jsonl").string();
  std::string text;
  for (const ItemResult& r : results)
    if (r.status == ItemResult::kFailed)
      text += nlohmann::json{{"id", r.id}, {"audio", r.audio}, {"line", r.line}, {"error", r.error}}.dump() + "\n";
  std::error_code ec;
  if (text.empty()) {
    fs::remove(path, ec);
    return;
  }
  const std::string tmp = temp_path_for(path);
  {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    if (!f) throw RuntimeError(path + ": cannot write the failures file");
  }
  fs::rename(tmp, path, ec);  // replaces the last run's list: it describes this run
  if (ec) throw RuntimeError(path + ": cannot write the failures file (" + ec.message() + ")");
}

BatchSummary run_batch(const std::shared_ptr<const Model>& model, const std::vector<BatchItem>& items,
                       const BatchOptions& o, int workers, const std::function<void(const ItemResult&, int)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  fs::create_directories(o.out_dir);
  BatchOptions opt = o;
  if (opt.worker.empty()) opt.worker = default_worker();
  if (workers <= 0) workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  workers = std::min<int>(workers, std::max<size_t>(items.size(), 1));
  BatchSummary sum;
  sum.results.resize(items.size());
  std::atomic<size_t> next{0};
  std::mutex mu;
  int finished = 0;
  auto work = [&] {
    for (size_t i; (i = next.fetch_add(1)) < items.size();) {
      ItemResult r = run_item(model, items[i], opt);
      journal(r, opt);
      std::lock_guard<std::mutex> lock(mu);
      sum.results[i] = r;
      ++finished;
      if (progress) progress(sum.results[i], finished);
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  for (const ItemResult& r : sum.results) {
    (r.status == ItemResult::kRendered ? sum.rendered : r.status == ItemResult::kSkipped ? sum.skipped : sum.failed)++;
    sum.audio_seconds += r.audio_seconds;
  }
  write_failures(sum.results, o.out_dir);
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace motus::batch
