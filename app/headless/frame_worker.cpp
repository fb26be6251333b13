// furrow — the drawing thread (see frame_worker.h).
#include "frame_worker.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include "offscreen_context.h"

namespace furrow::headless {

namespace {

double threadCpuSeconds() {
    timespec t{};
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// Makes the calling thread `more` nicer (capped at 19) and returns its niceness. On Linux niceness
/// belongs to a thread, and the threads and processes it starts inherit it. Raising it needs no
/// privilege; if it fails anyway, the thread keeps its niceness (the recording is then only slower).
int makeThreadNicer(int more) {
    const pid_t self = ::gettid();
    errno = 0;
    const int now = ::getpriority(PRIO_PROCESS, static_cast<id_t>(self));
    if (now == -1 && errno != 0) return 0;
    if (more <= 0) return now;
    const int wanted = std::min(19, now + more);
    return ::setpriority(PRIO_PROCESS, static_cast<id_t>(self), wanted) == 0 ? wanted : now;
}

/// Puts a thread (0: the calling one) in the SCHED_BATCH class, keeping its niceness: the scheduler then does
/// not let it preempt a running thread when it wakes (a frame handed over, the pipe drained, a PNG queued), so
/// it takes its share of the core at the running thread's next tick or sleep instead of stopping one of the
/// simulation's threads mid-stage. No privilege is needed; if it fails, the thread keeps SCHED_OTHER.
bool makeBatch(pid_t thread) {
    sched_param none{};
    none.sched_priority = 0;
    return ::sched_setscheduler(thread, SCHED_BATCH, &none) == 0;
}

/// The ids of this process's threads that the drawing thread may have started: Mesa's raster threads
/// (llvmpipe-N) and those that kept the name they inherited (llvmpipe's compute-shader pool).
std::set<std::string> mesaThreads() {
    std::set<std::string> ids;
    std::error_code error;
    for (const auto& task : std::filesystem::directory_iterator("/proc/self/task", error)) {
        std::ifstream comm(task.path() / "comm");
        std::string name;
        if (std::getline(comm, name) && (name.rfind("llvmpipe", 0) == 0 || name == FrameWorker::kDrawingThreadName))
            ids.insert(task.path().filename().string());
    }
    return ids;
}

/// Makes a thread at least `niceness` nice (Mesa's shader cache thread is already at 19: left so), and
/// SCHED_BATCH if asked.
void makeAtLeastThisNice(const std::string& id, int niceness, bool batch) {
    const auto thread = static_cast<id_t>(std::stoi(id));
    errno = 0;
    const int now = ::getpriority(PRIO_PROCESS, thread);
    if (errno == 0 && now < niceness) ::setpriority(PRIO_PROCESS, thread, niceness);
    if (batch) makeBatch(static_cast<pid_t>(thread));
}

}  // namespace

FrameWorker::FrameWorker(const FrameWorkerSettings& settings) : settings_(settings) {
    thread_ = std::thread([this] { run(); });
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [this] { return ready_; });
    if (failed_) {
        lock.unlock();
        thread_.join();
        finished_ = true;
        std::rethrow_exception(error_);
    }
}

FrameWorker::~FrameWorker() {
    try {
        finish();
    } catch (...) {
    }
}

void FrameWorker::addBusy(int change) {
    const bool was = busyParts_ > 0;
    busyParts_ = failed_ ? 0 : std::max(0, busyParts_ + change);
    const bool now = busyParts_ > 0;
    if (now == was) return;
    busy_.store(now, std::memory_order_relaxed);
    if (settings_.coreSharingChanged) settings_.coreSharingChanged(now);
    const auto at = std::chrono::steady_clock::now();
    if (now) busySince_ = at;
    else times_.coreSharing += std::chrono::duration<double>(at - busySince_).count();
}

void FrameWorker::fail(std::exception_ptr error) {
    {
        std::lock_guard lock(mutex_);
        if (!error_) error_ = error;  // the first failure is the one to report
        failed_ = true;
        ready_ = true;
        pending_.reset();
        addBusy(0);  // nothing is at work any more
    }
    changed_.notify_all();
}

void FrameWorker::queuePng(std::string path, std::vector<std::uint8_t>& rgb) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [this] { return !pngPending_.has_value() || failed_; });
    if (failed_) throw std::runtime_error("the PNG encoder failed");  // error_ holds its own message
    // The frame's buffer goes to the PNG thread as it is (no copy); the drawing thread goes on with the PNG
    // thread's last buffer, already mapped.
    pngPending_.emplace(PngJob{std::move(path), std::move(rgb)});
    addBusy(+1);  // until the PNG thread has written it
    rgb = std::move(pngSpare_);
    pngSpare_.clear();
    lock.unlock();
    changed_.notify_all();
}

void FrameWorker::runPngEncoder() {
    for (;;) {
        PngJob job;
        {
            std::unique_lock lock(mutex_);
            changed_.wait(lock, [this] { return pngPending_.has_value() || pngQuit_; });
            if (!pngPending_) break;  // told to stop, and nothing left
            job = std::move(*pngPending_);
            pngPending_.reset();
        }
        changed_.notify_all();
        try {
            const double cpu = threadCpuSeconds();
            writePng(job.path, settings_.width, settings_.height, job.rgb);
            std::lock_guard lock(mutex_);
            times_.pngCpu += threadCpuSeconds() - cpu;
            pngSpare_ = std::move(job.rgb);
            addBusy(-1);
        } catch (...) {
            fail(std::current_exception());
            return;
        }
    }
}

void FrameWorker::run() {
    using clock = std::chrono::steady_clock;
    ::pthread_setname_np(::pthread_self(), kDrawingThreadName);
    std::thread png;
    try {
        // The context and the shaders at the caller's priority, so that the recording starts as fast as
        // before (on a loaded machine a nicer thread would take seconds over the shader compilation).
        const std::set<std::string> before = mesaThreads();
        OffscreenContext context(settings_.width, settings_.height);
        render::Renderer renderer(&OffscreenContext::getProcAddress);
        // Then nicer: this thread, the threads llvmpipe started with the context, and what starts from
        // here on (ffmpeg, the PNG thread), which inherits this thread's niceness.
        const int niceness = makeThreadNicer(settings_.niceness);
        const bool batch = settings_.batchScheduling && makeBatch(0);
        for (const std::string& id : mesaThreads())
            if (!before.count(id)) makeAtLeastThisNice(id, niceness, batch);
        if (!settings_.moviePath.empty())
            movie_ = std::make_unique<MoviePipe>(settings_.ffmpeg, settings_.moviePath, settings_.width, settings_.height,
                                                 settings_.movieFramesPerSecond, settings_.ffmpegLog, settings_.movieEncoding);
        const bool pngs = !settings_.pngFolder.empty();
        if (pngs && settings_.pngThread) {
            png = std::thread([this] { runPngEncoder(); });
            ::pthread_setname_np(png.native_handle(), kPngThreadName);  // named before anyone can look
        }
        {
            std::lock_guard lock(mutex_);
            glDescription_ = renderer.glDescription();
            niceness_ = niceness;
            drawingThreadId_ = static_cast<int>(::gettid());
            batch_ = batch;
            ready_ = true;
            if (movie_) addBusy(+1);  // ffmpeg is starting (0.25 s of CPU: it loads some 200 libraries)
        }
        changed_.notify_all();
        if (movie_) {
            movie_->waitUntilEncoderIdle();
            std::lock_guard lock(mutex_);
            addBusy(-1);
        }
        std::vector<std::uint8_t> rgba, rgb;
        for (;;) {
            Job job;
            {
                std::unique_lock lock(mutex_);
                changed_.wait(lock, [this] { return pending_.has_value() || quit_; });
                if (!pending_) break;
                job = std::move(*pending_);
                pending_.reset();
            }
            changed_.notify_all();
            const double cpuStart = threadCpuSeconds();
            const auto start = clock::now();
            renderer.draw(job.snapshot, settings_.width, settings_.height);
            renderer.readPixelsBottomUp(settings_.width, settings_.height, rgba);
            const auto drawn = clock::now();
            double inlinePngCpu = 0;
            if (pngs && !job.pngName.empty()) {
                rgb.resize(static_cast<size_t>(settings_.width) * static_cast<size_t>(settings_.height) * 3);
                rgbaBottomUpToRgb(rgba.data(), settings_.width, settings_.height, rgb.data());
                std::string path = settings_.pngFolder + "/" + job.pngName;
                if (png.joinable()) {
                    queuePng(std::move(path), rgb);  // takes rgb's buffer, leaves the PNG thread's last one
                } else {
                    const double pngStart = threadCpuSeconds();
                    writePng(path, settings_.width, settings_.height, rgb);
                    inlinePngCpu = threadCpuSeconds() - pngStart;
                }
            }
            // The movie from the pixels as read back: its yuv420p straight from RGBA, no RGB copy. Then wait
            // until ffmpeg has encoded it, so that the core-sharing flag stays up while it does.
            if (movie_ && job.toMovie) movie_->writeRgbaBottomUp(rgba);
            const auto written = clock::now();
            if (movie_ && job.toMovie) movie_->waitUntilEncoderIdle();
            const double cpu = threadCpuSeconds() - cpuStart;
            std::lock_guard lock(mutex_);
            ++times_.frames;
            times_.drawing += std::chrono::duration<double>(drawn - start).count();
            times_.encoding += std::chrono::duration<double>(written - drawn).count();
            times_.drawingThreadCpu += cpu - inlinePngCpu;
            times_.pngCpu += inlinePngCpu;
            addBusy(-1);  // this frame's submit
        }
    } catch (...) {
        fail(std::current_exception());
    }
    // The PNG thread writes what it still holds, then stops.
    {
        std::lock_guard lock(mutex_);
        pngQuit_ = true;
    }
    changed_.notify_all();
    if (png.joinable()) png.join();
    changed_.notify_all();
}

void FrameWorker::submit(render::RenderSnapshot snapshot, const std::string& pngName, bool toMovie) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [this] { return !pending_.has_value() || failed_; });
    if (failed_) {
        lock.unlock();
        finish();  // rethrows
        return;
    }
    pending_.emplace(Job{std::move(snapshot), pngName, toMovie});
    addBusy(+1);  // until the drawing thread is done with it
    lock.unlock();
    changed_.notify_all();
}

void FrameWorker::finish() {
    if (finished_) return;
    finished_ = true;
    {
        std::lock_guard lock(mutex_);
        quit_ = true;
    }
    changed_.notify_all();
    if (thread_.joinable()) thread_.join();
    {
        std::lock_guard lock(mutex_);
        addBusy(-busyParts_);  // nothing is at work once the threads have stopped
    }
    std::exception_ptr error;
    {
        std::lock_guard lock(mutex_);
        error = error_;
    }
    // The movie is finished even after a failed frame, so what was encoded stays playable.
    if (movie_) {
        movieFrames_ = movie_->frames();
        try {
            movie_->finish();
        } catch (...) {
            if (!error) error = std::current_exception();
        }
        movieCpu_ = movie_->cpuSeconds();
    }
    if (error) std::rethrow_exception(error);
}

FrameTimes FrameWorker::times() const {
    std::lock_guard lock(mutex_);
    return times_;
}

std::string FrameWorker::glDescription() const {
    std::lock_guard lock(mutex_);
    return glDescription_;
}

}  // namespace furrow::headless
