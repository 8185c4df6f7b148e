// A small pool of worker threads that runs one task per index and returns when all are done.
#pragma once

#include <atomic>
#include <cstdint>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace locotest {

/// Runs fn(i) for i in [0, n) on the workers and the calling thread, once per block of steps (a task is one
/// character's block, see World::advance): workers spin briefly between batches, then sleep. Which thread
/// runs which index varies; the tasks must be independent (each touches only its own character and engine).
class StepPool {
 public:
  /// @param threads total threads including the caller (1 = everything runs on the caller)
  explicit StepPool(int threads);
  ~StepPool();
  StepPool(const StepPool&) = delete;
  StepPool& operator=(const StepPool&) = delete;

  int threads() const { return int(workers_.size()) + 1; }
  /// @param fn must stay alive until run returns; exceptions inside fn terminate (catch them in fn)
  void run(int n, const std::function<void(int)>& fn);

 private:
  void work();
  void drain(uint64_t batch);

  std::vector<std::thread> workers_;
  std::atomic<const std::function<void(int)>*> fn_{nullptr};
  std::atomic<int> n_{0};
  std::atomic<uint64_t> next_{0};  // (batch << 32) | next index
  std::atomic<int> remaining_{0};
  uint64_t batch_ = 0;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::condition_variable wake_;
};

}  // namespace locotest
