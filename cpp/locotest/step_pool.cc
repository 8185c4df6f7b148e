#include "locotest/step_pool.h"

#include <chrono>

namespace locotest {

StepPool::StepPool(int threads) {
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { work(); });
}

StepPool::~StepPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

void StepPool::drain(uint64_t batch) {
  // next_ holds (batch << 32 | index): a thread claims an index only of the batch it was woken for
  for (;;) {
    uint64_t v = next_.load(std::memory_order_acquire);
    if ((v >> 32) != batch) return;
    const int i = int(v & 0xffffffffu);
    if (i >= n_.load(std::memory_order_acquire)) return;
    if (!next_.compare_exchange_weak(v, v + 1, std::memory_order_acq_rel)) continue;
    (*fn_.load(std::memory_order_acquire))(i);
    remaining_.fetch_sub(1, std::memory_order_acq_rel);
  }
}

void StepPool::run(int n, const std::function<void(int)>& fn) {
  if (workers_.empty() || n <= 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  uint64_t batch;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    batch = ++batch_;
    fn_.store(&fn, std::memory_order_release);
    n_.store(n, std::memory_order_release);
    remaining_.store(n, std::memory_order_release);
    next_.store(batch << 32, std::memory_order_release);
  }
  wake_.notify_all();
  drain(batch);
  while (remaining_.load(std::memory_order_acquire) > 0) std::this_thread::yield();
}

void StepPool::work() {
  uint64_t seen = 0;
  for (;;) {
    // spin a little for the next step's batch, then sleep until woken
    const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(200);
    auto current = [&] { return next_.load(std::memory_order_acquire) >> 32; };
    while (current() == seen && !stop_ && std::chrono::steady_clock::now() < until) std::this_thread::yield();
    if (current() == seen && !stop_) {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || current() != seen; });
    }
    if (stop_) return;
    seen = current();
    drain(seen);
  }
}

}  // namespace locotest
