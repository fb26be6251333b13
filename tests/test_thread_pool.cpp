// furrow tests — the thread pool's adaptive mode (engine/src/thread_pool.h): where a worker is held up
// (its core given to another program), the pool finds the caller alone faster and runs the loops there;
// where the workers help, it keeps them; solo must win by the margin; a later probe undoes a choice the
// machine no longer supports. The pool's clock is injected: each loop costs what the test says its mode
// costs (a parallel loop with a held-up worker, a solo loop of the caller's work), so the decisions do
// not depend on this machine's speed or load.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "thread_pool.h"

namespace furrow {
namespace {

/// The injected clock: simulated nanoseconds, advanced by the loops' tasks.
std::atomic<std::int64_t> simulatedNanoseconds{0};
double simulatedSeconds() { return 1e-9 * static_cast<double>(simulatedNanoseconds.load()); }

/// What the loops of a run did: how many ran on the caller alone, how many chunks ran off it.
struct LoopCount {
    int soloLoops = 0, parallelLoops = 0, chunksOffCaller = 0;
};

/// Runs `loops` loops of 4 chunks on the simulated clock; a loop costs soloCost on the caller alone and
/// parallelCost with the workers (unit: microseconds). Counts the last `counted` loops.
LoopCount runLoops(ThreadPool& pool, int loops, int counted, std::int64_t soloCost, std::int64_t parallelCost) {
    const auto caller = std::this_thread::get_id();
    LoopCount count;
    std::atomic<int> off{0};
    for (int loop = 0; loop < loops; ++loop) {
        const bool counting = loop >= loops - counted;
        bool solo = false;
        pool.forChunks(4, [&](int chunk) {
            if (chunk == 0) {  // once per loop, on whichever thread runs it
                solo = pool.loopSolo();
                simulatedNanoseconds.fetch_add(1000 * (solo ? soloCost : parallelCost));
            }
            if (counting && std::this_thread::get_id() != caller) off.fetch_add(1);
        });
        if (counting) ++(solo ? count.soloLoops : count.parallelLoops);
    }
    count.chunksOffCaller = off.load();
    return count;
}

/// Loops past both probe windows, well inside the exploit phase that follows.
constexpr int kPastTheProbes = 2 * ThreadPool::kTuningProbeLoops + 500;

TEST(ThreadPool, SlowWorkerMakesTheLoopsRunOnTheCaller) {
    ThreadPool pool(2);
    pool.setClock(simulatedSeconds);
    // The caller's four chunks take 80 us alone; with the worker, a chunk it holds keeps the loop 2 ms.
    const LoopCount count = runLoops(pool, kPastTheProbes, 400, 80, 2000);
    EXPECT_EQ(count.soloLoops, 400);
    EXPECT_EQ(count.chunksOffCaller, 0);
}

TEST(ThreadPool, HelpfulWorkerKeepsTheLoopsParallel) {
    ThreadPool pool(2);
    pool.setClock(simulatedSeconds);
    // 200 us of work: two threads halve it.
    const LoopCount count = runLoops(pool, kPastTheProbes, 400, 200, 100);
    EXPECT_EQ(count.parallelLoops, 400);
}

TEST(ThreadPool, SoloMustBeFivePercentFasterToBeChosen) {
    ThreadPool a(2), b(2);
    a.setClock(simulatedSeconds);
    b.setClock(simulatedSeconds);
    EXPECT_EQ(runLoops(a, kPastTheProbes, 100, 960, 1000).parallelLoops, 100) << "4 % faster alone: kept parallel";
    EXPECT_EQ(runLoops(b, kPastTheProbes, 100, 940, 1000).soloLoops, 100) << "6 % faster alone: solo";
}

TEST(ThreadPool, ALaterProbeGivesTheWorkersBackWhenTheyHelpAgain) {
    ThreadPool pool(2);
    pool.setClock(simulatedSeconds);
    ASSERT_EQ(runLoops(pool, kPastTheProbes, 100, 80, 2000).soloLoops, 100);
    // The other program is gone: the next probe windows (after the exploit phase) find two threads faster.
    const int untilNextProbes = ThreadPool::kTuningExploitLoops - (kPastTheProbes - 2 * ThreadPool::kTuningProbeLoops);
    const LoopCount count = runLoops(pool, untilNextProbes + kPastTheProbes, 400, 200, 100);
    EXPECT_EQ(count.parallelLoops, 400);
}

TEST(ThreadPool, SlowFirstLoopsDoNotTurnTheProbeSolo) {
    // A world's first loops restore and rebuild its list (here 60 loops at 3 ms each, all in the probe's
    // first, parallel slice); after them two threads halve the work. The slices' medians keep the workers.
    ThreadPool pool(2);
    pool.setClock(simulatedSeconds);
    int parallelLoops = 0;
    for (int loop = 0; loop < kPastTheProbes; ++loop) {
        bool solo = false;
        pool.forChunks(4, [&](int chunk) {
            if (chunk != 0) return;
            solo = pool.loopSolo();
            const std::int64_t cost = loop < ThreadPool::kTuningSliceLoops ? 3000 : solo ? 200 : 100;
            simulatedNanoseconds.fetch_add(1000 * cost);
        });
        if (loop >= kPastTheProbes - 400) parallelLoops += !solo;
    }
    EXPECT_EQ(parallelLoops, 400);
}

TEST(ThreadPool, ItsLoopCountsSayWhichModeEachLoopRanIn) {
    // The counts a benchmark reports (World::loopCounts): every loop of more than one chunk, by the mode
    // it ran in (the tuner's, or the solo flag's); a one-chunk loop has no choice and is not counted.
    ThreadPool pool(2);
    pool.setClock(simulatedSeconds);
    const LoopCount count = runLoops(pool, kPastTheProbes, kPastTheProbes, 80, 2000);
    ASSERT_GT(count.parallelLoops, 0);  // the probe's parallel slices
    ASSERT_GT(count.soloLoops, count.parallelLoops);
    EXPECT_EQ(pool.parallelLoops(), count.parallelLoops);
    EXPECT_EQ(pool.soloLoops(), count.soloLoops);
    pool.forChunks(1, [](int) {});
    std::atomic<bool> shared{true};
    pool.setSoloFlag(&shared);
    pool.forChunks(4, [](int) {});
    pool.setSoloFlag(nullptr);
    EXPECT_EQ(pool.parallelLoops(), count.parallelLoops);
    EXPECT_EQ(pool.soloLoops(), count.soloLoops + 1);
    pool.resize(1);
    pool.resize(2);
    EXPECT_EQ(pool.parallelLoops() + pool.soloLoops(), 0) << "counted from the pool's start";
}

TEST(ThreadPool, WeightedSharesRunEveryChunkOnce) {
    // Shares cut by weight (all of it in one chunk, zeros, even weights, a heavy head or tail): every
    // chunk runs exactly once, on whichever thread, in parallel and solo loops alike.
    ThreadPool pool(2);
    const std::vector<std::vector<std::int32_t>> weights = {
        {0, 0, 0, 0, 0, 0, 0}, {100, 0, 0, 0, 0, 0, 0}, {0, 0, 0, 0, 0, 0, 100}, {1, 1, 1, 1, 1, 1, 1},
        {50, 40, 1, 1, 1}, {1, 1, 1, 40, 50}, {7}, {3, 9}};
    for (int round = 0; round < 3 * ThreadPool::kTuningProbeLoops / static_cast<int>(weights.size()); ++round)
        for (const auto& weight : weights) {
            std::vector<std::atomic<int>> runs(weight.size());
            pool.forChunks(static_cast<int>(weight.size()), weight.data(), [&](int chunk) { runs[static_cast<size_t>(chunk)]++; });
            for (size_t chunk = 0; chunk < weight.size(); ++chunk) ASSERT_EQ(runs[chunk].load(), 1) << "chunk " << chunk;
        }
}

TEST(ThreadPool, GivenSharesRunEveryChunkOnce) {
    // Shares given by their ends (forChunksInShares): empty shares, a share of everything, ends past the
    // loop's chunks or before the last share's (clamped), none: every chunk runs exactly once.
    for (const int threads : {2, 3}) {
        ThreadPool pool(threads);
        const std::vector<std::vector<std::int32_t>> ends = {{0, 0}, {7, 7}, {3, 5}, {20, 2}, {-4, 1}, {1, 6}};
        for (int round = 0; round < 3 * ThreadPool::kTuningProbeLoops / static_cast<int>(ends.size()); ++round)
            for (const auto& end : ends)
                for (const std::int32_t* given : {end.data(), static_cast<const std::int32_t*>(nullptr)}) {
                    std::vector<std::atomic<int>> runs(7);
                    pool.forChunksInShares(7, given, [&](int chunk) { runs[static_cast<size_t>(chunk)]++; });
                    for (size_t chunk = 0; chunk < runs.size(); ++chunk)
                        ASSERT_EQ(runs[chunk].load(), 1) << threads << " threads, chunk " << chunk;
                }
    }
}

TEST(ThreadPool, ATaskMayWaitForAnEarlierChunkOfItsShareOrOfAnEarlierShare) {
    // The order kernelsThenGathers relies on (forChunksInShares): here each chunk waits for the one
    // before it, the first of a share for the last of the share before, so the loop runs as one chain
    // across the threads (more threads than this machine's cores: a thread waited for may be preempted).
    // A claim out of order, or a thread that takes another share before its own, would hang the loop.
    constexpr int kChunks = 16;
    for (const int threads : {2, 3, 4}) {
        ThreadPool pool(threads);
        pool.setTuning(false);
        std::vector<std::int32_t> ends;
        for (int t = 1; t < threads; ++t) ends.push_back(kChunks * t / threads);
        for (int loop = 0; loop < 200; ++loop) {
            std::vector<std::atomic<int>> link(kChunks);  // 1 + the link before (0: not yet)
            pool.forChunksInShares(kChunks, ends.data(), [&](int chunk) {
                int before = 0;
                if (chunk > 0)
                    for (int spin = 0; (before = link[static_cast<size_t>(chunk - 1)].load(std::memory_order_acquire)) == 0; ++spin) {
                        if (spin < 2000) ThreadPool::spinPause();
                        else std::this_thread::yield();
                    }
                link[static_cast<size_t>(chunk)].store(before + 1, std::memory_order_release);
            });
            ASSERT_EQ(link[kChunks - 1].load(), kChunks) << threads << " threads";
        }
        EXPECT_EQ(pool.soloLoops(), 0);
        EXPECT_EQ(pool.parallelLoops(), 200);
    }
}

}  // namespace
}  // namespace furrow
