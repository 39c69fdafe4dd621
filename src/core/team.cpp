// A fixed team of threads (see core/team.h); moved here unchanged from the DEM engine.
#include "jampack/core/team.h"

#ifdef __SSE2__
#include <emmintrin.h>
#endif

namespace jampack {

namespace {
// A waiter polls with a pause kPause times, then with yields (which let another thread of the
// machine run) up to kSpin polls; an idle worker then sleeps.
constexpr int kPause = 64, kSpin = 4096;
void Pause(int s) {
#ifdef __SSE2__
  if (s < kPause) {
    _mm_pause();
    return;
  }
#endif
  (void)s;
  std::this_thread::yield();
}
}  // namespace

Team::Team(int threads) : size_(threads < 1 ? 1 : std::size_t(threads)) {
  for (std::size_t t = 1; t < size_; ++t) workers_.emplace_back([this, t] { Work(t); });
}

Team::~Team() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_.store(true);
    gen_.fetch_add(1);
  }
  cv_.notify_all();
  for (std::thread& w : workers_) w.join();
}

void Team::Run(const std::function<void(std::size_t)>& fn) {
  fn_ = &fn;
  done_.store(0);
  {
    std::lock_guard<std::mutex> lock(m_);
    gen_.fetch_add(1);  // release the workers
  }
  cv_.notify_all();
  fn(0);
  for (int s = 0; done_.load() != size_ - 1; ++s) Pause(s);
}

void Team::Work(std::size_t t) {
  std::uint64_t seen = 0;
  for (;;) {
    std::uint64_t g;
    int s = 0;
    while ((g = gen_.load()) == seen && s < kSpin) Pause(s++);
    if (g == seen) {
      std::unique_lock<std::mutex> lock(m_);
      cv_.wait(lock, [&] { return gen_.load() != seen; });
      g = gen_.load();
    }
    seen = g;
    if (stop_.load()) return;
    (*fn_)(t);
    done_.fetch_add(1);
  }
}

}  // namespace jampack
