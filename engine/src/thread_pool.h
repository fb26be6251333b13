// furrow — a small fork-join pool for the step's parallel loops.
//
// Work is split into chunks whose boundaries do not depend on the thread count; each chunk writes
// only its own outputs (per-chunk partial sums, per-body results), and the caller merges chunk
// results in chunk order. So any thread count gives bit-identical results. No floating-point atomics.
//
// Scheduling: thread t first works through its own contiguous share of the chunks, the same share in
// every loop, so a grain's data stays in one core's cache from stage to stage; a thread that runs out
// takes the chunks left in the others' shares (a descheduled worker on a shared machine costs at most
// the chunk it holds). The caller works too and sleeps until the last claimed chunk is done.
//
// On a shared machine that chunk can hold up every loop (the worker's core is given to someone else
// for milliseconds), and two threads then run slower than one. So the pool now and then times ~100
// steps' worth of loops with its workers and as many on the caller alone, in alternating slices of
// 60 loops, and uses the mode whose median slice was faster for the next ~6000 steps (Tuning): the
// slices of both modes see the same mix of loops (a world's first loops restore and rebuild its list,
// a list build now and then costs several steps), and a median is not moved by one slow slice.
// Results do not depend on it.
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace furrow {

class ThreadPool {
public:
    explicit ThreadPool(int threads = 1);
    ~ThreadPool();
    ThreadPool(const ThreadPool&) = delete;
    ThreadPool& operator=(const ThreadPool&) = delete;

    int threads() const { return count_; }
    void resize(int threads);
    /// While *flag is true, loops run on the calling thread alone and the workers sleep: another
    /// program (the app drawing its window) gets the other cores without stalling a loop on a
    /// descheduled worker. Results do not change. flag must outlive the pool (nullptr: none).
    void setSoloFlag(const std::atomic<bool>* flag) { soloFlag_ = flag; }
    /// Whether the pool chooses between its workers and the calling thread alone by timing them (Tuning,
    /// the default), or runs every loop of more than one chunk on all threads (false: tests and
    /// benchmarks of the parallel paths, which the tuner may leave unused on a loaded machine). Kept
    /// across resize. Results do not change.
    void setTuning(bool tuning) { tuningOn_ = tuning; }
    /// Loops per mode in a probe phase of the adaptive mode (see Tuning): the phase is twice as long.
    static constexpr int kTuningProbeLoops = 600;
    /// Loops per slice of a probe phase (slices alternate between the modes, parallel first).
    static constexpr int kTuningSliceLoops = 60;
    /// Loops of the exploit phase between two pairs of probe windows.
    static constexpr int kTuningExploitLoops = 60 * kTuningProbeLoops;
    /// The clock the adaptive mode times its probe windows with (unit: seconds, any origin). The default
    /// is std::chrono::steady_clock; a test injects its own to decide what each loop costs.
    using Clock = double (*)();
    void setClock(Clock clock);
    /// Whether the loop now running (or, between loops, the last one) runs on the calling thread alone.
    bool loopSolo() const { return loopSolo_; }
    /// Loops of more than one chunk since the pool started, with workers to share them: run on all
    /// threads, and on the calling thread alone (the tuner's solo mode or the solo flag). For benchmarks.
    std::int64_t parallelLoops() const { return parallelLoops_; }
    std::int64_t soloLoops() const { return soloLoops_; }

    /// Runs task(chunk) for chunk in [0, chunkCount), on all threads; returns when all are done.
    /// The task is called through a plain function pointer: nothing is allocated per loop.
    template <class Task>
    void forChunks(int chunkCount, Task&& task) {
        forChunks(chunkCount, static_cast<const std::int32_t*>(nullptr), static_cast<Task&&>(task));
    }
    /// The same, with each thread's contiguous share cut to hold about the same total of weight[chunk]
    /// (an estimate of each chunk's cost, >= 0; nullptr: the same number of chunks): where the work of a
    /// loop is bunched in a few chunks, the threads then seldom take each other's chunks and a chunk's
    /// data stays on one core. Which thread runs a chunk changes no result.
    template <class Task>
    void forChunks(int chunkCount, const std::int32_t* weight, Task&& task) {
        using Callable = std::remove_reference_t<Task>;
        run(chunkCount, [](void* context, int chunk) { (*static_cast<Callable*>(context))(chunk); },
            const_cast<void*>(static_cast<const void*>(&task)), weight, nullptr);
    }
    /// The same, with the shares given: share t < threads() - 1 ends at shareEnd[t] (ascending, at most
    /// chunkCount), the last one at chunkCount (shareEnd nullptr: the same number of chunks each). A
    /// caller whose loops visit the same chunks (or some of them) cuts them all at the same chunks, so
    /// a chunk's data stays on one core from loop to loop, where each loop's own weights would cut each
    /// at another place. Which thread runs a chunk changes no result. Each thread starts on its own share
    /// and a share's chunks are claimed in ascending order (the caller's share 0, and a solo loop, run
    /// in chunk order), so a task may wait for a task of an earlier chunk of its share or of an earlier
    /// share (kernelsThenGathers): that one is claimed first, by a thread that waits only for earlier ones.
    template <class Task>
    void forChunksInShares(int chunkCount, const std::int32_t* shareEnd, Task&& task) {
        using Callable = std::remove_reference_t<Task>;
        run(chunkCount, [](void* context, int chunk) { (*static_cast<Callable*>(context))(chunk); },
            const_cast<void*>(static_cast<const void*>(&task)), nullptr, shareEnd);
    }

    /// One pause of a spin-wait (a task waiting for another thread's task: a CPU hint, no syscall).
    static void spinPause();
    /// Where forChunks with weights cuts the threads' shares: ends[t], t < threads - 1, the chunk share t
    /// ends at, each share holding about the same total of weight[chunk] (the chunk that straddles a cut
    /// goes to the share it weighs more in; weight nullptr or all zero: the same number of chunks each).
    static void weightedShareEnds(const std::int32_t* weight, int chunkCount, int threads, std::vector<std::int32_t>& ends);

private:
    using TaskFn = void (*)(void*, int);
    /// One thread's share of a loop: the next chunk to claim (tagged with the job number, so a late
    /// worker can neither run nor swallow a chunk of a newer job) and the end of the share.
    struct alignas(64) Share {
        std::atomic<std::uint64_t> claim{0};
        std::atomic<int> end{0};
    };
    void run(int chunkCount, TaskFn function, void* context, const std::int32_t* weight, const std::int32_t* shareEnd);
    void runParallel(int chunkCount, TaskFn function, void* context, const std::int32_t* weight,
                     const std::int32_t* shareEnd);
    void start(int threads);
    void stop();
    void workerLoop(int self);
    bool claimFrom(Share& share, std::uint32_t job, int& chunk);
    void drain(std::uint32_t job, int self);

    std::vector<std::thread> workers_;
    int count_ = 1;  ///< threads including the caller; fixed while the workers run
    std::unique_ptr<Share[]> shares_;
    std::vector<std::int32_t> weightedEnds_;  ///< runParallel's scratch (weightedShareEnds)
    std::mutex mutex_;
    std::condition_variable wake_;
    std::condition_variable done_;
    alignas(64) std::atomic<std::uint32_t> job_{0};  ///< current job number (0: none yet)
    alignas(64) std::atomic<int> completed_{0};      ///< chunks of the current job finished
    alignas(64) std::atomic<int> chunkCount_{0};     ///< a late worker may read it as the next job starts
    TaskFn taskFunction_ = nullptr;                  ///< published with job_ (release/acquire)
    void* taskContext_ = nullptr;
    std::atomic<bool> quit_{false};
    std::atomic<int> sleepers_{0};          ///< workers waiting on wake_ (the caller notifies only then)
    std::atomic<bool> callerSleeps_{false};  ///< the caller waits on done_ (the last chunk's thread notifies only then)
    const std::atomic<bool>* soloFlag_ = nullptr;
    bool tuningOn_ = true;  ///< setTuning
    Clock clock_;
    bool loopSolo_ = true;  ///< written by run before the loop's tasks start (published to the workers with job_)
    std::int64_t parallelLoops_ = 0, soloLoops_ = 0;  ///< (the calling thread's counts)

    /// Adaptive mode for shared machines: a worker descheduled by another program holds up every loop
    /// it has a chunk in, and two threads can then be slower than one. The pool times a window of loops
    /// in each mode now and then and uses the faster one in between (results are the same either way).
    struct Tuning {
        static constexpr int kProbeLoops = kTuningProbeLoops;  ///< loops per mode and probe phase (about 100 steps)
        static constexpr int kSliceLoops = kTuningSliceLoops;
        static constexpr int kSlices = kProbeLoops / kSliceLoops;  ///< slices per mode and probe phase
        static_assert(kProbeLoops % kSliceLoops == 0);
        static constexpr int kExploitLoops = kTuningExploitLoops;  ///< loops between probes
        static constexpr double kSoloMargin = 0.95;            ///< solo must be 5 % faster to be chosen
        enum class Phase { probe, exploit } phase = Phase::probe;
        int left = 2 * kProbeLoops;   ///< loops left in this phase
        int slice = 0;                ///< the running loop's slice of the probe (even: parallel, odd: solo)
        std::array<double, kSlices> parallelSeconds{}, soloSeconds{};  ///< wall time of each slice
        bool solo = false;            ///< the mode of the exploit phase
    } tuning_;
    /// Whether this loop runs on the caller alone, and whether to time it (probe phases).
    bool tunedSolo(bool& timed);
    void tuningDone(double seconds);
};

}  // namespace furrow
