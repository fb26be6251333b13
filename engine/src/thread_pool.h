// furrow — a small fork-join pool for the step's parallel loops.
//
// Work is split into chunks whose boundaries do not depend on the thread count; each chunk writes
// only its own outputs (per-chunk partial sums, per-body results), and the caller merges chunk
// results in chunk order. So any thread count gives bit-identical results. No floating-point atomics.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace furrow {

class ThreadPool {
public:
    explicit ThreadPool(int threads = 1);
    ~ThreadPool();
    ThreadPool(const ThreadPool&) = delete;
    ThreadPool& operator=(const ThreadPool&) = delete;

    int threads() const { return static_cast<int>(workers_.size()) + 1; }
    void resize(int threads);

    /// Runs task(chunk) for chunk in [0, chunkCount), on all threads; returns when all are done.
    void forChunks(int chunkCount, const std::function<void(int)>& task);

private:
    void start(int threads);
    void stop();
    void workerLoop();
    void drain();

    std::vector<std::thread> workers_;
    std::mutex mutex_;
    std::condition_variable wake_;
    std::atomic<std::uint64_t> generation_{0};
    std::atomic<int> nextChunk_{0};
    std::atomic<int> busyWorkers_{0};
    int chunkCount_ = 0;
    const std::function<void(int)>* task_ = nullptr;
    bool quit_ = false;
};

}  // namespace furrow
