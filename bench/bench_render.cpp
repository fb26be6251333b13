// furrow — rendering benchmark: frames per second of the drawing itself (draw + read back, no PNG
// encoding) at 1280x720 with the paper's 20 000 grains, and how much recording a movie slows the
// simulation down. Plain timing, run on purpose; figures go to bench/RESULTS.md ("Rendering",
// "Simulation slowdown when recording").
//
//   furrow_bench_render [STATE] [--frames N] [--steps N] [--every N] [--repeat N] [--not-sharing] [--before-issue11]
//                       [--nice N] [--x264-threads N] [--preset P] [--compact] [--png-inline] [--no-batch] [--other-row]
//
// The slowdown part records "movie" and "movie + PNG" (and with --not-sharing "movie, not sharing" and "movie +
// PNG, not sharing": the same recording without the core-sharing flag, FrameWorker::coreSharingFlag given to
// World::setCoreSharingFlag, i.e. as at session 9's end (df925a4) but for the PNG's CRC; --before-issue11 adds
// the recording as it was before issue 11's changes: niceness 0, x264 veryfast with its own thread count and
// lookahead, PNG on the drawing thread, SCHED_OTHER, not sharing; the PNG encoder, the renderer, llvmpipe's
// thread count and the movie's yuv420p conversion are today's in every row, they are one for all).
//
// Rows, and the host's drift: this machine's speed drifts by more than a recording costs within minutes (the
// same simulation ran at 3221, 3636 and 2710 steps/s in three rounds of session 10's quiet window). So every
// recording run is bracketed by two "no frames" runs, N R1 N R2 N R1 N ... (one N between each pair of
// recording runs, --repeat rounds of every recording row), and a run's slowdown is its rate against the mean
// of the N runs just before and just after it: a drift linear over those three runs cancels. The medians of
// those slowdowns over the rounds are reported, with the drift between the two brackets ("drift").
//
// Row length: 54 000 steps by default, a frame every 450 steps (the paper scene's 10 frames per unit of
// simulated time, `furrow render`'s default): 120 frames, 4 s of movie at 30 frames/s. What a user records is
// longer still (`furrow render` records the whole run by default: the paper run's 1.9 million steps are
// some 4 200 frames; the app's Record panel records until stopped), so a row's one-off costs, ffmpeg's start
// (0.25-0.4 s of CPU) and the movie's end, weigh more in it than in a real recording: the "steady" column
// gives the limit of a long recording, the slowdown between the first quarter of the row and its last step
// (against the same steps of the N runs), without the start and the end. --steps 18000 gives the 40-frame rows
// of the sections before session 11.
//
// Each rate counts the whole recording, the worker's start (context, ffmpeg) and the end of the movie (its
// last frames are encoded when it is finished) included; that end is also timed apart ("finish").
//
// On a shared machine the wall-time slowdown of a few per cent is below the noise of a few runs, so
// each run also books CPU time: the simulation's threads (this one and the pool's, from
// /proc/self/task/*/schedstat), the recording's (the process's CPU beyond the simulation's threads,
// i.e. the drawing thread, the PNG thread, llvmpipe's raster threads, plus ffmpeg's from wait4), per
// frame and as a share of the machine (CPU over wall time x cores), and the other programs' share of
// the machine during the run (/proc/stat). --nice, --x264-threads, --preset, --compact (veryfast, B-frames and
// lookahead instead of zerolatency), --png-inline and --no-batch (SCHED_OTHER) change the recording of the
// "movie" and "movie + PNG" rows (FrameWorkerSettings); --other-row adds "movie + PNG, SCHED_OTHER" (the rows'
// recording but SCHED_OTHER). LP_NUM_THREADS in the environment sets llvmpipe's raster threads (read once, at
// the first context; OffscreenContext makes it 0 unless it is set).
//
// STATE: a saved paper-scene state (default build/bench-cache/paper_plow.state, the mound formed);
// without one, a synthetic 20 000-grain bed (a jittered lattice) is drawn and the movie part is skipped.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <sys/resource.h>
#include <unistd.h>

#include "bed_file.h"
#include "frame_worker.h"
#include "image_output.h"
#include "offscreen_context.h"
#include "renderer.h"
#include "scene_file.h"
#include "snapshot.h"

namespace {

using clock_type = std::chrono::steady_clock;
double seconds(clock_type::time_point a, clock_type::time_point b) { return std::chrono::duration<double>(b - a).count(); }

/// The outcome of one run of the slowdown part.
struct Timing {
    double stepsPerSecond = 0;
    double steadyStepsPerSecond = 0;  ///< from the first quarter of the steps to the last (a frame just handed over at both ends)
    double finishSeconds = 0;         ///< the movie's end: the frames still queued in ffmpeg encoded
    double startSeconds = 0;          ///< the worker's start: the caller waits for the context and the shaders
    double sharedShare = 0;           ///< the part of the wall time the simulation ran on one thread (core-sharing flag up)
    double simulationCpuPerStep = 0;  ///< CPU seconds of the stepping thread and the pool's workers per step
    double recordingCpu = 0;          ///< CPU seconds of the process beyond the simulation's threads, plus ffmpeg's
    double drawingCpu = 0, pngCpu = 0, ffmpegCpu = 0;  ///< its parts the FrameWorker measures (s)
    double restCpu = 0;               ///< the remainder: llvmpipe's raster threads, starting and stopping the worker, Mesa's shader cache
    double recordingShare = 0;        ///< recordingCpu over (wall time x cores)
    double othersShare = 0;           ///< other programs' CPU over (wall time x cores), from /proc/stat
    int frames = 0;
};

/// A thread of this process, from /proc/self/task: its id, name and CPU time so far.
struct ProcessThread {
    int id = 0;
    std::string name;
    double cpuSeconds = 0;
};

std::vector<ProcessThread> processThreads() {
    std::vector<ProcessThread> threads;
    for (const auto& entry : std::filesystem::directory_iterator("/proc/self/task")) {
        ProcessThread t;
        t.id = std::atoi(entry.path().filename().c_str());
        std::ifstream comm(entry.path() / "comm");
        std::getline(comm, t.name);
        // schedstat's first field: nanoseconds on a CPU (finer than stat's clock ticks).
        std::ifstream schedstat(entry.path() / "schedstat");
        double nanoseconds = 0;
        if (schedstat >> nanoseconds) t.cpuSeconds = 1e-9 * nanoseconds;
        threads.push_back(t);
    }
    return threads;
}

double threadCpuSeconds() {
    timespec t{};
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double usageSeconds(int who) {
    rusage usage{};
    ::getrusage(who, &usage);
    return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
           1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

/// The machine's CPU time from /proc/stat's first line (clock ticks, all cores): busy and in total.
struct MachineTicks {
    double busy = 0, total = 0;
};
MachineTicks machineTicks() {
    std::ifstream stat("/proc/stat");
    std::string cpu;
    double user = 0, nice = 0, system = 0, idle = 0, iowait = 0, irq = 0, softirq = 0, steal = 0;
    stat >> cpu >> user >> nice >> system >> idle >> iowait >> irq >> softirq >> steal;
    MachineTicks t;
    t.total = user + nice + system + idle + iowait + irq + softirq + steal;
    t.busy = t.total - idle - iowait;
    return t;
}

std::string loadAverage() {
    std::ifstream file("/proc/loadavg");
    std::string line;
    std::getline(file, line);
    return line + "\n";
}

/// A 20 000-grain bed 500 d long, 40 d deep, with random speeds (for a colour range).
furrow::render::RenderSnapshot syntheticSnapshot() {
    furrow::render::RenderSnapshot snap;
    snap.domainLength = 500;
    std::mt19937 random(1);
    std::uniform_real_distribution<float> jitter(-0.05f, 0.05f), speed(0.f, 4.f);
    for (int j = 0; j < 40; ++j)
        for (int i = 0; i < 500; ++i) {
            snap.grainX.push_back(static_cast<float>(i) + 0.5f * static_cast<float>(j % 2) + jitter(random));
            snap.grainY.push_back(0.5f + 0.87f * static_cast<float>(j) + jitter(random));
            snap.grainRadius.push_back(0.45f + jitter(random));
            snap.grainValue.push_back(speed(random));
        }
    snap.grainsUniform = false;
    snap.grainScale.low = 0;
    snap.grainScale.high = 4;
    snap.grainScale.label = "speed, lab frame [sqrt(g d)]";
    snap.camera = {120, 30, 115};
    return snap;
}

}  // namespace

int main(int argc, char** argv) {
    std::string statePath = "build/bench-cache/paper_plow.state";
    int frames = 60;
    long long steps = 54000, every = 450;
    int repeat = 3;
    int niceness = -1, encoderThreads = -1;  // -1: the FrameWorker's defaults
    std::string preset;
    bool pngInline = false, baseline = false, compact = false, beforeIssue11 = false, noBatch = false, otherRow = false;
    for (int a = 1; a < argc; ++a) {
        if (!std::strcmp(argv[a], "--frames") && a + 1 < argc) frames = std::atoi(argv[++a]);
        else if (!std::strcmp(argv[a], "--nice") && a + 1 < argc) niceness = std::max(0, std::atoi(argv[++a]));
        else if (!std::strcmp(argv[a], "--x264-threads") && a + 1 < argc) encoderThreads = std::max(0, std::atoi(argv[++a]));
        else if (!std::strcmp(argv[a], "--preset") && a + 1 < argc) preset = argv[++a];
        else if (!std::strcmp(argv[a], "--png-inline")) pngInline = true;
        else if (!std::strcmp(argv[a], "--compact")) compact = true;
        else if (!std::strcmp(argv[a], "--not-sharing")) baseline = true;
        else if (!std::strcmp(argv[a], "--no-before")) baseline = false;  // the default since session 11
        else if (!std::strcmp(argv[a], "--before-issue11")) beforeIssue11 = true;
        else if (!std::strcmp(argv[a], "--no-batch")) noBatch = true;
        else if (!std::strcmp(argv[a], "--other-row")) otherRow = true;
        else if (!std::strcmp(argv[a], "--steps") && a + 1 < argc) steps = std::atoll(argv[++a]);
        else if (!std::strcmp(argv[a], "--every") && a + 1 < argc) every = std::atoll(argv[++a]);
        else if (!std::strcmp(argv[a], "--repeat") && a + 1 < argc) repeat = std::max(1, std::atoi(argv[++a]));
        else statePath = argv[a];
    }
    const int width = 1280, height = 720;
    const double aspect = static_cast<double>(width) / height;

    // The scene and its state (or the synthetic bed).
    std::unique_ptr<furrow::World> world;
    furrow::Scene scene;
    if (std::filesystem::exists(statePath)) {
        scene = furrow::loadSceneFile(std::string(FURROW_SOURCE_DIR) + "/assets/scenes/paper.toml");
        world = std::make_unique<furrow::World>(scene.params);
        world->restoreState(furrow::loadState(statePath));
        std::printf("state %s: %d grains, step %lld\n", statePath.c_str(), world->state().grainCount,
                    static_cast<long long>(world->state().step));
    } else {
        std::printf("no state at %s: a synthetic 20 000-grain bed (movie part skipped)\n", statePath.c_str());
    }

    // 1. The drawing itself: draw + glReadPixels (which waits for llvmpipe; bottom row first, as the recording
    //    reads it), PNG encoding timed apart.
    {
        furrow::headless::OffscreenContext context(width, height);
        furrow::render::Renderer renderer(&furrow::headless::OffscreenContext::getProcAddress);
        std::printf("%s\n", renderer.glDescription().c_str());
        struct Case {
            const char* name;
            furrow::render::RenderSnapshot snap;
        };
        std::vector<Case> cases;
        double snapshotMs = 0, snapshotCpuMs = 0;
        if (world) {
            const auto camera = furrow::render::defaultCamera(*world, aspect);
            furrow::render::SnapshotSettings look;
            look.coloring = furrow::render::GrainColoring::speedLab;
            // As the recording calls it: one snapshot at a time, handed on (each call allocates its own arrays).
            cases.push_back({"grains by speed", furrow::render::makeSnapshot(*world, look, camera)});
            const int calls = 50;
            const auto t0 = clock_type::now();
            const double cpu0 = threadCpuSeconds();
            for (int k = 0; k < calls; ++k) {
                furrow::render::RenderSnapshot handedOn = furrow::render::makeSnapshot(*world, look, camera);
                if (handedOn.grainX.empty()) std::printf("empty snapshot\n");
            }
            snapshotCpuMs = 1e3 * (threadCpuSeconds() - cpu0) / calls;
            snapshotMs = 1e3 * seconds(t0, clock_type::now()) / calls;
            furrow::CoarseGrainer grainer(furrow::render::fieldGridFor(*world, camera, aspect, 0.5, 1.0));
            grainer.sample(*world);
            const auto fields = grainer.fields();
            look.field = furrow::findFieldOption("pressure");
            look.streamlines = true;
            cases.push_back({"pressure field + streamlines", furrow::render::makeSnapshot(*world, look, camera, &fields)});
        } else {
            cases.push_back({"grains by speed (synthetic)", syntheticSnapshot()});
        }
        std::vector<std::uint8_t> rgba, rgb;
        for (auto& c : cases) {
            for (int k = 0; k < 3; ++k) renderer.draw(c.snap, width, height);  // warm-up (shader JIT)
            renderer.readPixelsBottomUp(width, height, rgba);
            double drawSum = 0, readSum = 0;
            const double cpu0 = usageSeconds(RUSAGE_SELF);
            for (int k = 0; k < frames; ++k) {
                const auto t0 = clock_type::now();
                renderer.draw(c.snap, width, height);
                const auto t1 = clock_type::now();
                renderer.readPixelsBottomUp(width, height, rgba);
                const auto t2 = clock_type::now();
                drawSum += seconds(t0, t1);
                readSum += seconds(t1, t2);
            }
            const double cpuMs = 1e3 * (usageSeconds(RUSAGE_SELF) - cpu0) / frames;  // this thread and llvmpipe's
            rgb.resize(rgba.size() / 4 * 3);
            furrow::headless::rgbaBottomUpToRgb(rgba.data(), width, height, rgb.data());
            // The PNG as the recording's PNG thread writes it, frame after frame: the first call's CPU apart (its
            // buffers are new pages, each faulted in: about 15 ms more on this virtual machine), then the mean of 5.
            double pngCpu = threadCpuSeconds();
            furrow::headless::writePng("/tmp/furrow_bench_render.png", width, height, rgb);
            const double firstPngMs = 1e3 * (threadCpuSeconds() - pngCpu);
            pngCpu = threadCpuSeconds();
            for (int k = 0; k < 5; ++k) furrow::headless::writePng("/tmp/furrow_bench_render.png", width, height, rgb);
            const double pngMs = 1e3 * (threadCpuSeconds() - pngCpu) / 5;
            const double frameMs = 1e3 * (drawSum + readSum) / frames;
            std::printf("%-32s %d grains: %.1f ms/frame = %.1f frames/s (submit %.1f + raster/readback %.1f ms), CPU %.1f ms/frame; "
                        "PNG encoding %.1f ms CPU (the first %.1f)\n",
                        c.name, static_cast<int>(c.snap.grainX.size()), frameMs, 1e3 / frameMs, 1e3 * drawSum / frames,
                        1e3 * readSum / frames, cpuMs, pngMs, firstPngMs);
        }
        if (world) std::printf("makeSnapshot (grains by speed): %.2f ms CPU a call (%.2f ms wall), on the stepping thread\n", snapshotCpuMs, snapshotMs);
    }
    if (!world || steps <= 0 || every <= 0) return 0;

    // 2. Simulation slowdown: the same steps with and without frames recorded every `every` steps.
    const std::string ffmpeg = furrow::headless::findFfmpeg("");
    if (ffmpeg.empty()) {
        std::printf("no ffmpeg on PATH: movie part skipped\n");
        return 0;
    }
    const furrow::State start = world->captureState();
    struct Mode {
        const char* name;
        bool movie = false, png = false;
        furrow::headless::FrameWorkerSettings settings;
        bool shareCores = true;  ///< the simulation on one thread while the recording works (coreSharingFlag)
    };
    furrow::headless::FrameWorkerSettings now;  // the recording as the app and furrow render do it (defaults)
    now.width = width;
    now.height = height;
    now.ffmpeg = ffmpeg;
    now.ffmpegLog = "/tmp/furrow_bench_render_ffmpeg.log";
    if (niceness >= 0) now.niceness = niceness;
    if (encoderThreads >= 0) now.movieEncoding.threads = encoderThreads;
    if (!preset.empty()) now.movieEncoding.preset = preset;
    if (pngInline) now.pngThread = false;
    if (noBatch) now.batchScheduling = false;
    if (compact) now.movieEncoding = furrow::headless::MovieEncoding::compact();
    std::vector<Mode> modes = {{"no frames", false, false, now}, {"movie", true, false, now}, {"movie + PNG", true, true, now}};
    if (otherRow) {
        furrow::headless::FrameWorkerSettings other = now;
        other.batchScheduling = false;
        modes.push_back({"movie + PNG, SCHED_OTHER", true, true, other});
    }
    if (baseline) {  // the recording at session 9's end (df925a4): the simulation keeps both threads
        modes.push_back({"movie, not sharing", true, false, now, false});
        modes.push_back({"movie + PNG, not sharing", true, true, now, false});
    }
    if (beforeIssue11) {  // the recording before the changes of issue 11
        furrow::headless::FrameWorkerSettings before = now;
        before.movieEncoding.preset = "veryfast";
        before.batchScheduling = false;
        before.niceness = 0;
        before.movieEncoding.threads = 0;
        before.movieEncoding.lowLatency = false;
        before.pngThread = false;
        modes.push_back({"movie + PNG, before", true, true, before, false});
    }
    const int processors = static_cast<int>(::sysconf(_SC_NPROCESSORS_ONLN));
    const double tick = 1.0 / static_cast<double>(::sysconf(_SC_CLK_TCK));

    auto run = [&](const Mode& mode) {
        world->restoreState(start);
        // The simulation's threads: this one and the pool's workers, which carry this thread's name
        // (llvmpipe's, Mesa's shader cache thread and the FrameWorker's have names of their own).
        std::vector<int> simulation;
        const auto threads = processThreads();
        const auto self = std::find_if(threads.begin(), threads.end(), [](const ProcessThread& t) { return t.id == ::gettid(); });
        for (const auto& t : threads)
            if (self != threads.end() && t.name == self->name) simulation.push_back(t.id);
        auto simulationCpu = [&] {
            double sum = 0;
            for (const auto& t : processThreads())
                if (std::find(simulation.begin(), simulation.end(), t.id) != simulation.end()) sum += t.cpuSeconds;
            return sum;
        };
        const MachineTicks machine0 = machineTicks();
        const double process0 = usageSeconds(RUSAGE_SELF), children0 = usageSeconds(RUSAGE_CHILDREN), simulation0 = simulationCpu();
        const auto t0 = clock_type::now();
        std::unique_ptr<furrow::headless::FrameWorker> worker;
        if (mode.movie || mode.png) {
            furrow::headless::FrameWorkerSettings settings = mode.settings;
            if (mode.movie) settings.moviePath = "/tmp/furrow_bench_render.mp4";
            if (mode.png) settings.pngFolder = "/tmp";
            worker = std::make_unique<furrow::headless::FrameWorker>(settings);
            if (mode.shareCores) world->setCoreSharingFlag(worker->coreSharingFlag());
        }
        const auto started = clock_type::now();
        furrow::render::SnapshotSettings look;
        look.coloring = furrow::render::GrainColoring::speedLab;
        Timing timing;
        // The steady part: from the first chunk boundary at or past a quarter of the steps (ffmpeg long started), just
        // after that frame's hand-over, to the last one's: each chunk of steps in it is followed by one frame.
        const long long steadyFrom = (steps / 4 + every - 1) / every * every;
        long long steadyDone = steps;
        auto steadyStart = clock_type::now();
        for (long long done = 0; done < steps;) {
            world->step(every);
            done += every;
            if (worker) worker->submit(furrow::render::makeSnapshot(*world, look, furrow::render::defaultCamera(*world, aspect)),
                                       "furrow_bench_render_frame.png", mode.movie);
            if (done == steadyFrom) {
                steadyStart = clock_type::now();
                steadyDone = done;
            }
        }
        const auto stepped = clock_type::now();
        if (worker) worker->finish();
        world->setCoreSharingFlag(nullptr);
        const auto t1 = clock_type::now();
        const double simulationSeconds = simulationCpu() - simulation0;
        const double process = usageSeconds(RUSAGE_SELF) - process0, children = usageSeconds(RUSAGE_CHILDREN) - children0;
        const MachineTicks machine1 = machineTicks();
        const double wall = seconds(t0, t1);
        timing.stepsPerSecond = static_cast<double>(steps) / wall;
        timing.steadyStepsPerSecond = steadyDone < steps ? static_cast<double>(steps - steadyDone) / seconds(steadyStart, stepped) : 0;
        timing.finishSeconds = seconds(stepped, t1);
        timing.startSeconds = seconds(t0, started);
        timing.simulationCpuPerStep = simulationSeconds / static_cast<double>(steps);
        timing.recordingCpu = process - simulationSeconds + children;
        if (worker) {
            const auto t = worker->times();
            timing.frames = t.frames;
            timing.drawingCpu = t.drawingThreadCpu;
            timing.pngCpu = t.pngCpu;
            timing.ffmpegCpu = worker->movieCpuSeconds();
            timing.restCpu = timing.recordingCpu - t.drawingThreadCpu - t.pngCpu - timing.ffmpegCpu;
            timing.sharedShare = mode.shareCores ? t.coreSharing / wall : 0;
        }
        timing.recordingShare = timing.recordingCpu / (wall * processors);
        const double busy = (machine1.busy - machine0.busy) * tick, total = (machine1.total - machine0.total) * tick;
        timing.othersShare = total > 0 ? std::max(0.0, busy - process - children) / total : 0;
        return timing;
    };
    auto median = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        const size_t n = v.size();
        return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
    };
    std::printf("load average before: %s", loadAverage().c_str());
    // N R1 N R2 N ... N: every recording run between two "no frames" runs (see the top of this file).
    std::vector<std::vector<Timing>> results(modes.size());
    std::vector<std::vector<double>> slowdowns(modes.size()), steadySlowdowns(modes.size()), drifts(modes.size());
    results[0].push_back(run(modes[0]));
    std::printf("  %s %.0f steps/s (others %.0f %%)\n", modes[0].name, results[0].back().stepsPerSecond, 100 * results[0].back().othersShare);
    for (int r = 0; r < repeat; ++r) {
        std::printf("  round %d:", r + 1);
        for (size_t m = 1; m < modes.size(); ++m) {
            const Timing recorded = run(modes[m]);
            const Timing before = results[0].back();
            const Timing after = run(modes[0]);
            results[m].push_back(recorded);
            results[0].push_back(after);
            const double reference = 0.5 * (before.stepsPerSecond + after.stepsPerSecond);
            const double steadyReference = 0.5 * (before.steadyStepsPerSecond + after.steadyStepsPerSecond);
            slowdowns[m].push_back(100 * (1 - recorded.stepsPerSecond / reference));
            steadySlowdowns[m].push_back(100 * (1 - recorded.steadyStepsPerSecond / steadyReference));
            drifts[m].push_back(100 * std::fabs(after.stepsPerSecond - before.stepsPerSecond) / reference);
            std::printf(" | %s %.0f (%.1f %%, steady %.1f %%) %s %.0f", modes[m].name, recorded.stepsPerSecond, slowdowns[m].back(),
                        steadySlowdowns[m].back(), modes[0].name, after.stepsPerSecond);
        }
        std::printf("\n");
    }
    std::printf("load average after: %s", loadAverage().c_str());
    std::printf("simulation, %lld steps, a frame every %lld steps (%lld frames), %d threads on %d cores, 1280x720, medians of %d "
                "rounds, each recording run between two \"no frames\" runs; recording at niceness +%d%s, x264 %s%s, %d thread(s), PNG %s\n",
                steps, every, (steps + every - 1) / every, scene.params.numerics.threads, processors, repeat, now.niceness,
                now.batchScheduling ? " SCHED_BATCH" : "",
                now.movieEncoding.preset.c_str(), now.movieEncoding.lowLatency ? " zerolatency" : "", now.movieEncoding.threads, now.pngThread ? "on its own thread" : "on the drawing thread");
    std::printf("  %-26s %8s %9s %8s %6s %7s %7s %11s %33s %10s %7s %11s %7s\n", "", "steps/s", "slowdown", "steady", "drift", "start", "finish",
                "recording", "CPU per frame, ms: drawing/llvmpipe+rest/PNG/ffmpeg", "of cores", "shared", "sim CPU", "others");
    for (size_t m = 0; m < modes.size(); ++m) {
        std::vector<double> rate, starting, finish, perFrame, drawing, rest, png, encoder, share, shared, simCpu, others;
        for (const Timing& t : results[m]) {
            const double frameCount = std::max(1, t.frames);
            rate.push_back(t.stepsPerSecond);
            starting.push_back(t.startSeconds);
            finish.push_back(t.finishSeconds);
            shared.push_back(100 * t.sharedShare);
            perFrame.push_back(1e3 * t.recordingCpu / frameCount);
            drawing.push_back(1e3 * t.drawingCpu / frameCount);
            rest.push_back(1e3 * t.restCpu / frameCount);
            png.push_back(1e3 * t.pngCpu / frameCount);
            encoder.push_back(1e3 * t.ffmpegCpu / frameCount);
            share.push_back(100 * t.recordingShare);
            simCpu.push_back(1e6 * t.simulationCpuPerStep);
            others.push_back(100 * t.othersShare);
        }
        if (m == 0)
            std::printf("  %-26s %8.0f %9s %8s %6s %7s %7s %11s %33s %10s %7s %8.0f us %6.0f %%   (runs %.0f ... %.0f steps/s)\n", modes[m].name,
                        median(rate), "", "", "", "", "", "", "", "", "", median(simCpu), median(others), *std::min_element(rate.begin(), rate.end()),
                        *std::max_element(rate.begin(), rate.end()));
        else
            std::printf("  %-26s %8.0f %7.1f %% %6.1f %% %4.1f %% %5.2f s %5.2f s %6.1f ms/f %12.1f / %4.1f / %4.1f / %4.1f %8.1f %% %5.1f %% %8.0f us %6.0f %%\n",
                        modes[m].name, median(rate), median(slowdowns[m]), median(steadySlowdowns[m]), median(drifts[m]), median(starting),
                        median(finish), median(perFrame), median(drawing), median(rest), median(png), median(encoder), median(share), median(shared),
                        median(simCpu), median(others));
    }
    std::printf("  (slowdown: median over the rounds of 1 - the run's rate / the mean rate of the \"no frames\" runs just before and after\n"
                "   it; steady: the same from the first quarter of the steps to the last, without the movie's start and end (the limit of\n"
                "   a long recording); drift: median of how far those two \"no frames\" runs differ, over their mean; start: the worker's\n"
                "   constructor (context, shaders, ffmpeg spawned), the caller waiting; finish: the movie's end after the last step;\n"
                "   recording: CPU of the process beyond the simulation's threads plus ffmpeg's, per frame; of cores: that CPU over wall\n"
                "   time x cores; shared: the part of the wall time the core-sharing flag was up (the simulation on one thread); sim\n"
                "   CPU: the stepping and pool threads' CPU per step; others: CPU of other programs on the machine over the run, from\n"
                "   /proc/stat)\n");
    return 0;
}
