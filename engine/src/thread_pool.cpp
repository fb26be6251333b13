#include "thread_pool.h"

#include <algorithm>
#include <chrono>

#if defined(__x86_64__)
#include <immintrin.h>
#define FURROW_PAUSE() _mm_pause()
#else
#define FURROW_PAUSE() std::this_thread::yield()
#endif

namespace furrow {

namespace {
double steadySeconds() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

ThreadPool::ThreadPool(int threads) : clock_(steadySeconds) { start(threads); }
ThreadPool::~ThreadPool() { stop(); }

void ThreadPool::resize(int threads) {
    if (threads == this->threads()) return;
    stop();
    start(threads);
}

void ThreadPool::setClock(Clock clock) {
    clock_ = clock ? clock : steadySeconds;
    tuning_ = Tuning{};  // times from another clock do not compare with the old ones
}

void ThreadPool::start(int threads) {
    quit_.store(false, std::memory_order_relaxed);
    tuning_ = Tuning{};
    const int count = std::max(1, threads);
    count_ = count;  // before any worker starts: workers read it
    parallelLoops_ = soloLoops_ = 0;
    shares_ = std::make_unique<Share[]>(static_cast<size_t>(count));
    workers_.reserve(static_cast<size_t>(count - 1));
    for (int i = 1; i < count; ++i) workers_.emplace_back([this, i] { workerLoop(i); });
}

void ThreadPool::stop() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        quit_.store(true, std::memory_order_relaxed);
        job_.fetch_add(1, std::memory_order_seq_cst);
    }
    wake_.notify_all();
    for (auto& worker : workers_) worker.join();
    workers_.clear();
    count_ = 1;
}

bool ThreadPool::claimFrom(Share& share, std::uint32_t job, int& chunk) {
    std::uint64_t claim = share.claim.load(std::memory_order_acquire);
    do {
        if (static_cast<std::uint32_t>(claim >> 32) != job) return false;
        chunk = static_cast<int>(claim & 0xffffffffu);
        if (chunk >= share.end.load(std::memory_order_acquire)) return false;
    } while (!share.claim.compare_exchange_weak(claim, claim + 1, std::memory_order_acq_rel, std::memory_order_acquire));
    return true;
}

void ThreadPool::drain(std::uint32_t job, int self) {
    const int count = threads();
    int finished = 0;
    for (int k = 0; k < count; ++k) {  // own share first, then the others'
        Share& share = shares_[static_cast<size_t>((self + k) % count)];
        int chunk;
        while (claimFrom(share, job, chunk)) {
            taskFunction_(taskContext_, chunk);
            ++finished;
        }
    }
    // One count per thread and loop, not one per chunk: the counter's cache line then crosses between
    // the cores once per loop. Every chunk is claimed by now, so the caller waits only for chunks a
    // thread still runs.
    if (finished == 0) return;
    if (completed_.fetch_add(finished, std::memory_order_seq_cst) + finished == chunkCount_.load(std::memory_order_acquire) &&
        callerSleeps_.load(std::memory_order_seq_cst)) {
        std::lock_guard<std::mutex> lock(mutex_);  // the last chunk: wake the caller, who sleeps
        done_.notify_all();
    }
}

void ThreadPool::workerLoop(int self) {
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
            // Announce the sleep before checking for a job: a caller that publishes a job after this
            // sees the announcement and takes the lock to notify (seq_cst on both sides).
            std::unique_lock<std::mutex> lock(mutex_);
            sleepers_.fetch_add(1, std::memory_order_seq_cst);
            wake_.wait(lock, [&] { return job_.load(std::memory_order_seq_cst) != seen || quit_.load(std::memory_order_relaxed); });
            sleepers_.fetch_sub(1, std::memory_order_relaxed);
            now = job_.load(std::memory_order_acquire);
        }
        seen = now;
        if (quit_.load(std::memory_order_acquire)) return;  // written before the job number that woke us
        drain(now, self);
    }
}

bool ThreadPool::tunedSolo(bool& timed) {
    auto& t = tuning_;
    if (t.left <= 0) {  // next phase
        if (t.phase == Tuning::Phase::probe) {
            auto median = [](std::array<double, Tuning::kSlices> seconds) {
                std::sort(seconds.begin(), seconds.end());
                return 0.5 * (seconds[(Tuning::kSlices - 1) / 2] + seconds[Tuning::kSlices / 2]);
            };
            t.solo = median(t.soloSeconds) < Tuning::kSoloMargin * median(t.parallelSeconds);
            t.phase = Tuning::Phase::exploit, t.left = Tuning::kExploitLoops;
        } else {
            t.phase = Tuning::Phase::probe, t.left = 2 * Tuning::kProbeLoops;
            t.parallelSeconds.fill(0.0);
            t.soloSeconds.fill(0.0);
        }
    }
    timed = t.phase == Tuning::Phase::probe;
    if (timed) t.slice = (2 * Tuning::kProbeLoops - t.left) / Tuning::kSliceLoops;
    --t.left;
    return timed ? t.slice % 2 == 1 : t.solo;
}

void ThreadPool::tuningDone(double seconds) {
    auto& t = tuning_;
    if (t.phase != Tuning::Phase::probe) return;
    (t.slice % 2 == 1 ? t.soloSeconds : t.parallelSeconds)[static_cast<size_t>(t.slice / 2)] += seconds;
}

void ThreadPool::run(int chunkCount, TaskFn function, void* context, const std::int32_t* weight,
                     const std::int32_t* shareEnd) {
    const bool shared = soloFlag_ && soloFlag_->load(std::memory_order_relaxed);
    if (workers_.empty() || chunkCount <= 1 || shared) {
        loopSolo_ = true;
        if (!workers_.empty() && chunkCount > 1) ++soloLoops_;
        for (int chunk = 0; chunk < chunkCount; ++chunk) function(context, chunk);
        return;
    }
    bool timed = false;
    const bool solo = tuningOn_ && tunedSolo(timed);
    loopSolo_ = solo;
    ++(solo ? soloLoops_ : parallelLoops_);
    const double start = timed ? clock_() : 0.0;
    if (solo) {
        for (int chunk = 0; chunk < chunkCount; ++chunk) function(context, chunk);
        if (timed) tuningDone(clock_() - start);
        return;
    }
    runParallel(chunkCount, function, context, weight, shareEnd);
    if (timed) tuningDone(clock_() - start);
}

void ThreadPool::spinPause() { FURROW_PAUSE(); }

void ThreadPool::weightedShareEnds(const std::int32_t* weight, int chunkCount, int threads, std::vector<std::int32_t>& ends) {
    // Share t ends where the running sum of the weights passes (t + 1) / threads of their total.
    ends.resize(static_cast<size_t>(std::max(0, threads - 1)));
    std::int64_t total = 0;
    if (weight)
        for (int chunk = 0; chunk < chunkCount; ++chunk) total += weight[chunk];
    std::int64_t sum = 0;
    int chunk = 0;
    for (int t = 0; t + 1 < threads; ++t) {
        if (!weight || total <= 0) {
            ends[static_cast<size_t>(t)] = static_cast<std::int32_t>(static_cast<long>(chunkCount) * (t + 1) / threads);
            continue;
        }
        const std::int64_t target = total * (t + 1) / threads;
        while (chunk < chunkCount && sum + weight[chunk] <= target) sum += weight[chunk++];
        if (chunk < chunkCount && 2 * (target - sum) > weight[chunk]) sum += weight[chunk++];
        ends[static_cast<size_t>(t)] = chunk;
    }
}

void ThreadPool::runParallel(int chunkCount, TaskFn function, void* context, const std::int32_t* weight,
                             const std::int32_t* shareEnd) {
    const int count = threads();
    if (!shareEnd) weightedShareEnds(weight, chunkCount, count, weightedEnds_);
    // Publish the job without the lock: the workers are spinning between a step's loops; the lock and
    // the notification only when one sleeps (sleepers_, see workerLoop).
    std::uint32_t job = job_.load(std::memory_order_relaxed) + 1;
    if (job == 0) job = 1;
    taskFunction_ = function;
    taskContext_ = context;
    chunkCount_.store(chunkCount, std::memory_order_relaxed);
    completed_.store(0, std::memory_order_relaxed);
    for (int t = 0, begin = 0; t < count; ++t) {
        Share& share = shares_[static_cast<size_t>(t)];
        const int end = t + 1 == count ? chunkCount
                        : std::clamp(static_cast<int>(shareEnd ? shareEnd[t] : weightedEnds_[static_cast<size_t>(t)]), begin, chunkCount);
        // The claim (with the new job's tag) before the end: a thread still trying to claim a chunk of
        // the last job that reads the new end then sees the claim changed, and its claim fails.
        share.claim.store((static_cast<std::uint64_t>(job) << 32) | static_cast<std::uint32_t>(begin),
                          std::memory_order_relaxed);
        share.end.store(end, std::memory_order_release);
        begin = end;
    }
    job_.store(job, std::memory_order_seq_cst);  // publishes everything above
    if (sleepers_.load(std::memory_order_seq_cst) > 0) {
        { std::lock_guard<std::mutex> lock(mutex_); }  // a worker between its check and its wait holds it
        wake_.notify_all();
    }
    drain(job, 0);
    // Wait only for chunks a worker has claimed and not finished; sleep if it was preempted.
    for (int spin = 0; completed_.load(std::memory_order_acquire) < chunkCount && spin < 4000; ++spin) FURROW_PAUSE();
    if (completed_.load(std::memory_order_acquire) < chunkCount) {
        std::unique_lock<std::mutex> lock(mutex_);
        callerSleeps_.store(true, std::memory_order_seq_cst);
        done_.wait(lock, [&] { return completed_.load(std::memory_order_seq_cst) >= chunkCount; });
        callerSleeps_.store(false, std::memory_order_relaxed);
    }
}

}  // namespace furrow
