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
        job_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    for (auto& worker : workers_) worker.join();
    workers_.clear();
}

void ThreadPool::drain(std::uint32_t job) {
    for (;;) {
        // The claim counter carries its job number and is only advanced for that job (compare and
        // swap), so a late worker can neither run nor swallow a chunk of a newer job.
        std::uint64_t claim = claim_.load(std::memory_order_acquire);
        int chunk;
        do {
            if (static_cast<std::uint32_t>(claim >> 32) != job) return;
            chunk = static_cast<int>(claim & 0xffffffffu);
            if (chunk >= chunkCount_.load(std::memory_order_acquire)) return;
        } while (!claim_.compare_exchange_weak(claim, claim + 1, std::memory_order_acq_rel, std::memory_order_acquire));
        taskFunction_.load(std::memory_order_acquire)(taskContext_.load(std::memory_order_acquire), chunk);
        if (completed_.fetch_add(1, std::memory_order_acq_rel) + 1 == chunkCount_.load(std::memory_order_acquire)) {
            std::lock_guard<std::mutex> lock(mutex_);  // the last chunk: wake the caller if it sleeps
            done_.notify_all();
        }
    }
}

void ThreadPool::workerLoop() {
    std::uint32_t seen = 0;
    for (;;) {
        // Spin briefly (the step issues a few parallel loops in quick succession), then sleep: on a
        // shared machine a spinning thread takes the core from someone else's work.
        std::uint32_t now = job_.load(std::memory_order_acquire);
        for (int spin = 0; now == seen && spin < 4000; ++spin) {
            FURROW_PAUSE();
            now = job_.load(std::memory_order_acquire);
        }
        if (now == seen) {
            std::unique_lock<std::mutex> lock(mutex_);
            wake_.wait(lock, [&] { return job_.load(std::memory_order_acquire) != seen || quit_; });
            now = job_.load(std::memory_order_acquire);
        }
        seen = now;
        {
            std::lock_guard<std::mutex> lock(mutex_);
            if (quit_) return;
        }
        drain(now);
    }
}

void ThreadPool::run(int chunkCount, TaskFn function, void* context) {
    if (workers_.empty() || chunkCount <= 1) {
        for (int chunk = 0; chunk < chunkCount; ++chunk) function(context, chunk);
        return;
    }
    std::uint32_t job;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        job = job_.load(std::memory_order_relaxed) + 1;
        if (job == 0) job = 1;
        taskFunction_.store(function, std::memory_order_release);
        taskContext_.store(context, std::memory_order_release);
        chunkCount_.store(chunkCount, std::memory_order_release);
        completed_.store(0, std::memory_order_release);
        claim_.store(static_cast<std::uint64_t>(job) << 32, std::memory_order_release);
        job_.store(job, std::memory_order_release);
    }
    wake_.notify_all();
    drain(job);
    // Wait only for chunks a worker has claimed and not finished; sleep if it was preempted.
    for (int spin = 0; completed_.load(std::memory_order_acquire) < chunkCount && spin < 4000; ++spin) FURROW_PAUSE();
    if (completed_.load(std::memory_order_acquire) < chunkCount) {
        std::unique_lock<std::mutex> lock(mutex_);
        done_.wait(lock, [&] { return completed_.load(std::memory_order_acquire) >= chunkCount; });
    }
}

}  // namespace furrow
