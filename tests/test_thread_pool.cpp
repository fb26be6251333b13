// furrow tests — the thread pool's adaptive mode (engine/src/thread_pool.h): on a machine where a
// worker is held up (here: its chunks sleep, as if its core were given to another program), the pool
// finds the caller alone faster and runs the loops there; where the workers help, it keeps them.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "thread_pool.h"

namespace furrow {
namespace {

/// Runs `loops` loops of 4 chunks; a chunk run off the calling thread sleeps `workerDelay`. Returns how
/// many chunks of the last `counted` loops ran off the calling thread.
int chunksOffCaller(ThreadPool& pool, int loops, int counted, std::chrono::microseconds workerDelay,
                    std::chrono::microseconds callerWork) {
    const auto caller = std::this_thread::get_id();
    std::atomic<int> off{0};
    for (int loop = 0; loop < loops; ++loop) {
        const bool count = loop >= loops - counted;
        pool.forChunks(4, [&](int) {
            if (std::this_thread::get_id() != caller) {
                std::this_thread::sleep_for(workerDelay);
                if (count) off.fetch_add(1);
            } else {
                const auto end = std::chrono::steady_clock::now() + callerWork;
                while (std::chrono::steady_clock::now() < end) {
                }
            }
        });
    }
    return off.load();
}

// The two tuning tests below time real loops (the pool's adaptive mode measures wall time), so on a
// loaded machine they fail for reasons that are not the code's: tests must not depend on machine speed.
// They are disabled in the default suite; run them by hand on a quiet machine:
//   build/tests/furrow_tests --gtest_also_run_disabled_tests --gtest_filter='ThreadPool.DISABLED_*'
TEST(ThreadPool, DISABLED_SlowWorkerMakesTheLoopsRunOnTheCaller) {
    ThreadPool pool(2);
    // Past both probe windows (2 x kProbeLoops), well inside the exploit phase that follows.
    const int loops = 2 * ThreadPool::kTuningProbeLoops + 500;
    // The caller's chunks take 20 us, long enough for the worker to claim one of its own, which then
    // holds the loop up for 2 ms: alone, the caller needs 80 us.
    EXPECT_EQ(chunksOffCaller(pool, loops, 400, std::chrono::microseconds(2000), std::chrono::microseconds(20)), 0);
}

TEST(ThreadPool, DISABLED_HelpfulWorkerKeepsTheLoopsParallel) {
    ThreadPool pool(2);
    const int loops = 2 * ThreadPool::kTuningProbeLoops + 500;
    // The caller's chunks cost 50 us of work, the worker's nothing: two threads halve a loop.
    EXPECT_GT(chunksOffCaller(pool, loops, 400, std::chrono::microseconds(0), std::chrono::microseconds(50)), 0);
}

}  // namespace
}  // namespace furrow
