#pragma once
// A fixed team of threads for the short, closely following phases of a force loop (the DEM's
// step, the soft stage's evaluations). Unlike ParallelFor (core/parallel.h: independent long
// tasks, threads started per call), the threads live as long as the Team.
//
// Run(fn) calls fn(t) for t = 0..size()-1, t = 0 on the caller, and returns when all are done.
// Idle workers spin for a while (the phases follow each other closely), then sleep on a
// condition variable (so that a busy machine or a long serial stretch does not cost a core).
// Run is not reentrant and must be called from one thread at a time; fn must not throw.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace jampack {

class Team {
 public:
  explicit Team(int threads);  // threads < 1 counts as 1 (no worker thread)
  ~Team();
  Team(const Team&) = delete;
  Team& operator=(const Team&) = delete;
  std::size_t size() const { return size_; }
  void Run(const std::function<void(std::size_t)>& fn);

 private:
  void Work(std::size_t t);
  std::size_t size_;
  std::vector<std::thread> workers_;
  const std::function<void(std::size_t)>* fn_ = nullptr;
  std::atomic<std::uint64_t> gen_{0};
  std::atomic<std::size_t> done_{0};
  std::atomic<bool> stop_{false};
  std::mutex m_;
  std::condition_variable cv_;
};

}  // namespace jampack
