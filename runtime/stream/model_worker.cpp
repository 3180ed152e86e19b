#include "runtime/stream/model_worker.h"

#include <chrono>
#include <exception>

#include "runtime/logger.h"

namespace motus {

ModelWorker::~ModelWorker() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void ModelWorker::start() {
  if (!thread_.joinable()) thread_ = std::thread([this] { main(); });
}

void ModelWorker::submit(Job&& job) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    job_ = std::move(job);
  }
  cv_.notify_one();
}

std::optional<ModelWorker::Result> ModelWorker::take() {
  std::lock_guard<std::mutex> lock(mu_);
  std::optional<Result> r = std::move(result_);
  result_.reset();
  return r;
}

void ModelWorker::main() {
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || job_.has_value(); });
      if (stop_) return;
      job = std::move(*job_);
      job_.reset();
    }
    job.req.features = job.features.data();
    job.req.known = job.known.empty() ? nullptr : job.known.data();
    job.req.known_mask = job.mask.empty() ? nullptr : job.mask.data();
    Result r;
    r.k = job.k;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      auto out = model_.generate(std::span<const WindowRequest>(&job.req, 1), job.sampler);
      r.rep = std::move(out[0]);
    } catch (const std::exception& e) {
      logger().error("live: window {} failed: {}", job.k, e.what());
    } catch (...) {
      logger().error("live: window {} failed: unknown exception", job.k);
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::lock_guard<std::mutex> lock(mu_);
    result_ = std::move(r);
  }
}

}  // namespace motus
