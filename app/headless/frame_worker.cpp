// furrow — the drawing thread (see frame_worker.h).
#include "frame_worker.h"

#include <chrono>
#include <cstdio>
#include <vector>

#include "offscreen_context.h"

namespace furrow::headless {

FrameWorker::FrameWorker(const FrameWorkerSettings& settings) : settings_(settings) {
    if (!settings_.moviePath.empty())
        movie_ = std::make_unique<MoviePipe>(settings_.ffmpeg, settings_.moviePath, settings_.width, settings_.height,
                                             settings_.movieFramesPerSecond, settings_.ffmpegLog);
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

void FrameWorker::run() {
    using clock = std::chrono::steady_clock;
    try {
        OffscreenContext context(settings_.width, settings_.height);
        render::Renderer renderer(&OffscreenContext::getProcAddress);
        {
            std::lock_guard lock(mutex_);
            glDescription_ = renderer.glDescription();
            ready_ = true;
        }
        changed_.notify_all();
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
            const auto start = clock::now();
            renderer.draw(job.snapshot, settings_.width, settings_.height);
            renderer.readPixels(settings_.width, settings_.height, rgba);
            const auto drawn = clock::now();
            rgb.resize(rgba.size() / 4 * 3);
            for (size_t p = 0, n = rgba.size() / 4; p < n; ++p) {
                rgb[3 * p + 0] = rgba[4 * p + 0];
                rgb[3 * p + 1] = rgba[4 * p + 1];
                rgb[3 * p + 2] = rgba[4 * p + 2];
            }
            if (!settings_.pngFolder.empty() && !job.pngName.empty())
                writePng(settings_.pngFolder + "/" + job.pngName, settings_.width, settings_.height, rgb);
            if (movie_ && job.toMovie) movie_->write(rgb);
            const auto written = clock::now();
            std::lock_guard lock(mutex_);
            ++times_.frames;
            times_.drawing += std::chrono::duration<double>(drawn - start).count();
            times_.encoding += std::chrono::duration<double>(written - drawn).count();
        }
    } catch (...) {
        std::lock_guard lock(mutex_);
        error_ = std::current_exception();
        failed_ = true;
        ready_ = true;
        pending_.reset();
    }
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
