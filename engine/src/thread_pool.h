// furrow — a small fork-join pool for the step's parallel loops.
//
// Work is split into chunks whose boundaries do not depend on the thread count; each chunk writes
// only its own outputs (per-chunk partial sums, per-body results), and the caller merges chunk
// results in chunk order. So any thread count gives bit-identical results. No floating-point atomics.
//
// The caller works too and only waits for chunks that a worker has actually claimed: on a shared
// machine a descheduled worker costs at most the chunk it holds, not the whole loop.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <type_traits>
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
    /// The task is called through a plain function pointer: nothing is allocated per loop.
    template <class Task>
    void forChunks(int chunkCount, Task&& task) {
        using Callable = std::remove_reference_t<Task>;
        run(chunkCount, [](void* context, int chunk) { (*static_cast<Callable*>(context))(chunk); },
            const_cast<void*>(static_cast<const void*>(&task)));
    }

private:
    using TaskFn = void (*)(void*, int);
    void run(int chunkCount, TaskFn function, void* context);
    void start(int threads);
    void stop();
    void workerLoop();
    /// Claims and runs chunks of job `job` until none are left.
    void drain(std::uint32_t job);

    std::vector<std::thread> workers_;
    std::mutex mutex_;
    std::condition_variable wake_;
    std::condition_variable done_;
    std::atomic<std::uint32_t> job_{0};          ///< current job number (0: none yet)
    std::atomic<std::uint64_t> claim_{0};        ///< job << 32 | next chunk index
    std::atomic<int> completed_{0};              ///< chunks of the current job finished
    std::atomic<int> chunkCount_{0};
    std::atomic<TaskFn> taskFunction_{nullptr};
    std::atomic<void*> taskContext_{nullptr};
    bool quit_ = false;
};

}  // namespace furrow
