// furrow — a worker thread that owns the offscreen GL context: it draws the snapshots it is handed,
// reads each frame back and writes it (PNG and/or movie), while the caller keeps simulating.
// One frame is drawn while the next one waits; submit() blocks only when both slots are full.
//
// The recording shares the cores with the simulation's threads, which run in step (a stage waits for
// its slowest thread): a recording thread that preempts one of them stalls both. So the recording
// runs at a lower scheduling priority (niceness) in the SCHED_BATCH class once it has started (the
// context and the shaders are made at the caller's): the drawing thread, the llvmpipe threads its
// context started (none unless LP_NUM_THREADS is set: see OffscreenContext), the PNG thread and ffmpeg
// (both started after, so they inherit both); they take what the simulation leaves idle and whatever
// they need once it waits for them in submit(), and a wake-up of theirs does not preempt a running
// simulation thread. PNG files are encoded on a thread of their own, so that drawing the next frame and
// the movie do not wait for the PNG encoder.
//
// Even so, whenever a recording thread runs, it runs on a core one of the simulation's threads had, and
// the other one then waits for that thread's chunk at the end of the stage: both are stalled. So while
// the recording works (from a frame's submit() until it is drawn, its PNG written and ffmpeg has encoded
// it, and while ffmpeg starts), coreSharingFlag() is true: given to World::setCoreSharingFlag, the
// simulation then steps on its own thread and leaves the other core to the recording, losing a third of
// its speed for that time instead of all of it. Figures: bench/RESULTS.md, "Simulation slowdown when
// recording" and "Session 10: recording".
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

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
    MovieEncoding movieEncoding;  ///< x264 preset, quality and threads
    /// How much the recording yields the cores: its threads and ffmpeg run this much nicer than the
    /// thread that creates the worker (added to its niceness, capped at 19); 0 keeps the caller's.
    int niceness = 10;
    /// PNG files encoded on their own thread (true) or on the drawing thread between drawing and the movie.
    bool pngThread = true;
    /// The recording's threads and ffmpeg in the SCHED_BATCH class (at the same niceness): they do not
    /// preempt the simulation's threads when they wake, they wait for the next scheduler tick or a sleep.
    bool batchScheduling = true;
    /// Called when coreSharingFlag() goes up (true) or down (false), on whichever thread changes it, with the
    /// worker's lock held (keep it short): for a caller whose world's flag has other users too (the app's,
    /// which its window's drawing raises as well). Empty: none.
    std::function<void(bool)> coreSharingChanged;
};

/// Time spent per frame, summed (seconds).
struct FrameTimes {
    int frames = 0;
    double drawing = 0;   ///< draw + read back (glReadPixels waits for the rasterizer), wall time
    double encoding = 0;  ///< what follows on the drawing thread: PNG encoding (unless on its own thread) and the movie pipe, wall time
    double drawingThreadCpu = 0;  ///< CPU time of the drawing thread (llvmpipe's raster threads not included)
    double pngCpu = 0;            ///< CPU time of the PNG encoding, on whichever thread it runs
    double coreSharing = 0;       ///< wall time with coreSharingFlag() up (ends of spans reached so far)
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
    /// ffmpeg's CPU time (seconds), known after finish(); 0 without a movie.
    double movieCpuSeconds() const { return movieCpu_; }
    /// The niceness the recording's threads and ffmpeg run at (known once the constructor returns).
    int recordingNiceness() const { return niceness_; }
    /// Whether they run in the SCHED_BATCH class (known once the constructor returns).
    bool recordingBatch() const { return batch_; }
    /// The drawing thread's id (gettid; known once the constructor returns). Mesa's threads started from it
    /// carry its name until they name themselves, so the name alone does not single it out.
    int drawingThreadId() const { return drawingThreadId_; }

    /// True while the recording works: a frame submitted and not yet drawn, its PNG being encoded, ffmpeg
    /// starting or encoding a frame. Give it to World::setCoreSharingFlag (and take it back before the
    /// worker goes): the simulation then steps on one thread and the recording has the other core.
    const std::atomic<bool>* coreSharingFlag() const { return &busy_; }

    /// The drawing thread's name (in /proc/self/task/*/comm), and the PNG thread's.
    static constexpr const char* kDrawingThreadName = "furrow-frames";
    static constexpr const char* kPngThreadName = "furrow-png";

private:
    void run();
    void runPngEncoder();
    /// Hands a frame to the PNG thread (waits while it still encodes the one before): takes rgb's buffer
    /// and leaves in rgb the PNG thread's last one (or none).
    void queuePng(std::string path, std::vector<std::uint8_t>& rgb);
    void fail(std::exception_ptr error);
    /// One more (+1) or one less (-1) piece of the recording at work; sets busy_ (mutex_ held).
    void addBusy(int change);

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
    double movieCpu_ = 0;
    int niceness_ = 0;
    int drawingThreadId_ = 0;
    bool batch_ = false;
    int busyParts_ = 0;               ///< frames submitted and not drawn, PNGs queued or encoding, ffmpeg starting or encoding (mutex_)
    std::atomic<bool> busy_{false};   ///< busyParts_ > 0, read by the simulation's pool without the lock
    std::chrono::steady_clock::time_point busySince_;  ///< when busy_ last went up (mutex_)
    /// The PNG thread's one slot (guarded by mutex_): a file name and its pixels.
    struct PngJob {
        std::string path;
        std::vector<std::uint8_t> rgb;
    };
    std::optional<PngJob> pngPending_;
    std::vector<std::uint8_t> pngSpare_;  ///< the PNG thread's last pixel buffer, for the drawing thread's next frame
    bool pngQuit_ = false;
    std::thread thread_;
};

}  // namespace furrow::headless
