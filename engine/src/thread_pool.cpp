#include "thread_pool.h"

#include <algorithm>

#if defined(__x86_64__)
#include <immintrin.h>
#define FURROW_PAUSE() _mm_pause()
#else
#define FURROW_PAUSE() std::this_thread::yield()
#endif

namespace furrow {

ThreadPool::ThreadPool(int threads) { start(threads); }
ThreadPool::~ThreadPool() { stop(); }

void ThreadPool::resize(int threads) {
    if (threads == this->threads()) return;
    stop();
    start(threads);
}

void ThreadPool::start(int threads) {
    quit_ = false;
    const int extra = std::max(0, threads - 1);
    for (int i = 0; i < extra; ++i) workers_.emplace_back([this] { workerLoop(); });
}

void ThreadPool::stop() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        quit_ = true;
        generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    for (auto& worker : workers_) worker.join();
    workers_.clear();
}

void ThreadPool::drain() {
    for (;;) {
        const int chunk = nextChunk_.fetch_add(1, std::memory_order_relaxed);
        if (chunk >= chunkCount_) break;
        (*task_)(chunk);
    }
}

void ThreadPool::workerLoop() {
    std::uint64_t seen = 0;
    for (;;) {
        // Spin briefly (the step issues a few parallel loops in quick succession), then sleep.
        std::uint64_t now = generation_.load(std::memory_order_acquire);
        for (int spin = 0; now == seen && spin < 20000; ++spin) {
            FURROW_PAUSE();
            now = generation_.load(std::memory_order_acquire);
        }
        if (now == seen) {
            std::unique_lock<std::mutex> lock(mutex_);
            wake_.wait(lock, [&] { return generation_.load(std::memory_order_acquire) != seen; });
            now = generation_.load(std::memory_order_acquire);
        }
        seen = now;
        {
            std::lock_guard<std::mutex> lock(mutex_);
            if (quit_) return;
        }
        drain();
        busyWorkers_.fetch_sub(1, std::memory_order_acq_rel);
    }
}

void ThreadPool::forChunks(int chunkCount, const std::function<void(int)>& task) {
    if (workers_.empty() || chunkCount <= 1) {
        for (int chunk = 0; chunk < chunkCount; ++chunk) task(chunk);
        return;
    }
    {
        std::lock_guard<std::mutex> lock(mutex_);
        task_ = &task;
        chunkCount_ = chunkCount;
        nextChunk_.store(0, std::memory_order_relaxed);
        busyWorkers_.store(static_cast<int>(workers_.size()), std::memory_order_relaxed);
        generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    drain();
    // Wait for the workers; if one was preempted (a shared machine), give up the core to it.
    for (int spin = 0; busyWorkers_.load(std::memory_order_acquire) != 0; ++spin) {
        if (spin < 4000) FURROW_PAUSE();
        else std::this_thread::yield();
    }
}

}  // namespace furrow
