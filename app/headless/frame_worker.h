// furrow — a worker thread that owns the offscreen GL context: it draws the snapshots it is handed,
// reads each frame back and writes it (PNG and/or movie), while the caller keeps simulating.
// One frame is drawn while the next one waits; submit() blocks only when both slots are full.
#pragma once

#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "image_output.h"
#include "renderer.h"
#include "snapshot.h"

namespace furrow::headless {

struct FrameWorkerSettings {
    int width = 1280, height = 720;
    std::string pngFolder;        ///< write frame_NNNNNN.png here; empty: no PNG files
    std::string moviePath;        ///< H.264 movie; empty: none
    std::string ffmpeg;           ///< the ffmpeg executable (findFfmpeg)
    std::string ffmpegLog;        ///< ffmpeg's messages
    double movieFramesPerSecond = 30;
};

/// Time spent per frame, summed (seconds).
struct FrameTimes {
    int frames = 0;
    double drawing = 0;   ///< draw + read back (glReadPixels waits for the rasterizer)
    double encoding = 0;  ///< PNG encoding and the movie pipe
};

class FrameWorker {
public:
    /// Starts the thread, creates the context and the renderer there; throws their errors
    /// (render::RenderError, OutputError) before returning.
    explicit FrameWorker(const FrameWorkerSettings& settings);
    ~FrameWorker();
    FrameWorker(const FrameWorker&) = delete;
    FrameWorker& operator=(const FrameWorker&) = delete;

    /// Hands over a frame: written as pngName in the PNG folder (if both are set) and appended to the
    /// movie if toMovie. Rethrows a failure of an earlier frame.
    void submit(render::RenderSnapshot snapshot, const std::string& pngName, bool toMovie = true);
    /// Draws what is pending, stops the thread, finishes the movie; rethrows any failure.
    void finish();

    FrameTimes times() const;
    std::string glDescription() const;
    int movieFrames() const { return movieFrames_; }

private:
    void run();

    FrameWorkerSettings settings_;
    std::unique_ptr<MoviePipe> movie_;
    mutable std::mutex mutex_;
    std::condition_variable changed_;
    struct Job {
        render::RenderSnapshot snapshot;
        std::string pngName;
        bool toMovie = true;
    };
    std::optional<Job> pending_;
    bool ready_ = false, quit_ = false, failed_ = false, finished_ = false;
    std::exception_ptr error_;
    FrameTimes times_;
    std::string glDescription_;
    int movieFrames_ = 0;
    std::thread thread_;
};

}  // namespace furrow::headless
