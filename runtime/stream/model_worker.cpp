#include "runtime/stream/model_worker.h"

#include <algorithm>
#include <chrono>
#include <exception>

#include "runtime/logger.h"

#include "runtime/stream/features.h"

namespace motus {

ModelWorker::ModelWorker(WindowModel& model, int frames) : model_(model) {
  const size_t W = static_cast<size_t>(frames);
  job_.features.resize(W * kFeatureDim);
  job_.known.resize(W * static_cast<size_t>(model.rep_dim()));
  job_.mask.resize(W);
  job_.req.frames = frames;
  out_.resize(W * static_cast<size_t>(model.rep_dim()));
}

ModelWorker::~ModelWorker() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

double ModelWorker::measure(const float* features, uint64_t seed, const SamplerSettings& sampler, int runs) {
  WindowRequest r;
  r.features = features;
  r.frames = job_.req.frames;
  r.seed = seed;
  float* const out = out_.data();
  std::vector<double> t;
  for (int i = 0; i < runs; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    model_.generate_into(std::span<const WindowRequest>(&r, 1), sampler, std::span<float* const>(&out, 1));
    if (i > 0) t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  logger().debug("live: warm-up windows {:.1f} .. {:.1f} ms", t.front() * 1e3, t.back() * 1e3);
  return t[t.size() / 2];
}

void ModelWorker::start() {
  if (!thread_.joinable()) thread_ = std::thread([this] { main(); });
}

void ModelWorker::submit() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    pending_ = true;
    done_ = false;
  }
  cv_.notify_one();
}

bool ModelWorker::take(Result& out) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!done_) return false;
  done_ = false;
  out = result_;
  return true;
}

void ModelWorker::run() {
  job_.req.features = job_.features.data();
  job_.req.known = job_.known.data();
  job_.req.known_mask = job_.mask.data();
  job_.req.cursor = &job_.cursor;
  result_.k = job_.k;
  result_.ok = false;
  result_.rep = out_.data();
  const auto t0 = std::chrono::steady_clock::now();
  try {
    float* const out = out_.data();
    model_.generate_into(std::span<const WindowRequest>(&job_.req, 1), job_.sampler, std::span<float* const>(&out, 1));
    result_.ok = true;
  } catch (const std::exception& e) {
    logger().error("live: window {} failed: {}", job_.k, e.what());
  } catch (...) {
    logger().error("live: window {} failed: unknown exception", job_.k);
  }
  result_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void ModelWorker::main() {
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || pending_; });
      if (stop_) return;
      pending_ = false;
    }
    run();
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
  }
}

}  // namespace motus
