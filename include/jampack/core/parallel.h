#pragma once
// Independent tasks on a few threads (e.g. one packing per seed of an ensemble).
//
// ParallelFor runs fn(k) for every k in [0, count) on min(threads, count) std::threads
// (threads <= 0: std::thread::hardware_concurrency()). Tasks are handed out in index order;
// each task must only touch its own data, so results do not depend on the thread count. If
// tasks throw, the remaining tasks still run (a failed seed does not stop the others) and the
// exception of the lowest failing index is rethrown once all have finished.
#include <cstddef>
#include <functional>

namespace jampack {

void ParallelFor(std::size_t count, int threads, const std::function<void(std::size_t)>& fn);

// The thread count ParallelFor uses for `count` tasks.
int ThreadsFor(std::size_t count, int threads);

}  // namespace jampack
