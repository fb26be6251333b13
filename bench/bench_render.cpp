// furrow — rendering benchmark: frames per second of the drawing itself (draw + read back, no PNG
// encoding) at 1280x720 with the paper's 20 000 grains, and how much recording a movie slows the
// simulation down. Plain timing, run on purpose; figures go to bench/RESULTS.md ("Rendering").
//
//   furrow_bench_render [STATE] [--frames N] [--steps N] [--every N] [--repeat N]
//
// The slowdown part runs "no frames", "movie" and "movie + PNG" in turn --repeat times (default 3) and
// reports the medians of the rates and of the slowdowns paired within each round (same run, so the
// machine's load moves all three alike). Each rate counts the whole recording, ffmpeg's start and the
// end of the movie (its last frames are encoded when it is finished) included; that end is also timed
// apart ("finish"), since it is a one-off cost that a longer run spreads thinner.
//
// STATE: a saved paper-scene state (default build/bench-cache/paper_plow.state, the mound formed);
// without one, a synthetic 20 000-grain bed (a jittered lattice) is drawn and the movie part is skipped.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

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
    long long steps = 18000, every = 450;
    int repeat = 3;
    for (int a = 1; a < argc; ++a) {
        if (!std::strcmp(argv[a], "--frames") && a + 1 < argc) frames = std::atoi(argv[++a]);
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

    // 1. The drawing itself: draw + glReadPixels (which waits for llvmpipe), PNG encoding timed apart.
    {
        furrow::headless::OffscreenContext context(width, height);
        furrow::render::Renderer renderer(&furrow::headless::OffscreenContext::getProcAddress);
        std::printf("%s\n", renderer.glDescription().c_str());
        struct Case {
            const char* name;
            furrow::render::RenderSnapshot snap;
        };
        std::vector<Case> cases;
        double snapshotMs = 0;
        if (world) {
            const auto camera = furrow::render::defaultCamera(*world, aspect);
            furrow::render::SnapshotSettings look;
            look.coloring = furrow::render::GrainColoring::speedLab;
            const auto t0 = clock_type::now();
            for (int k = 0; k < 10; ++k) cases.push_back({"grains by speed", furrow::render::makeSnapshot(*world, look, camera)});
            snapshotMs = 1e3 * seconds(t0, clock_type::now()) / 10;
            cases.resize(1);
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
            renderer.readPixels(width, height, rgba);
            double drawSum = 0, readSum = 0;
            for (int k = 0; k < frames; ++k) {
                const auto t0 = clock_type::now();
                renderer.draw(c.snap, width, height);
                const auto t1 = clock_type::now();
                renderer.readPixels(width, height, rgba);
                const auto t2 = clock_type::now();
                drawSum += seconds(t0, t1);
                readSum += seconds(t1, t2);
            }
            rgb.resize(rgba.size() / 4 * 3);
            for (size_t p = 0; p < rgba.size() / 4; ++p) std::memcpy(&rgb[3 * p], &rgba[4 * p], 3);
            const auto p0 = clock_type::now();
            furrow::headless::writePng("/tmp/furrow_bench_render.png", width, height, rgb);
            const double pngMs = 1e3 * seconds(p0, clock_type::now());
            const double frameMs = 1e3 * (drawSum + readSum) / frames;
            std::printf("%-32s %d grains: %.1f ms/frame = %.1f frames/s (submit %.1f + raster/readback %.1f ms); PNG encoding %.0f ms\n",
                        c.name, static_cast<int>(c.snap.grainX.size()), frameMs, 1e3 / frameMs, 1e3 * drawSum / frames,
                        1e3 * readSum / frames, pngMs);
        }
        if (world) std::printf("makeSnapshot (grains by speed): %.2f ms\n", snapshotMs);
    }
    if (!world || steps <= 0 || every <= 0) return 0;

    // 2. Simulation slowdown: the same steps with and without a movie recorded every `every` steps.
    const std::string ffmpeg = furrow::headless::findFfmpeg("");
    if (ffmpeg.empty()) {
        std::printf("no ffmpeg on PATH: movie part skipped\n");
        return 0;
    }
    const furrow::State start = world->captureState();
    struct Timing {
        double stepsPerSecond = 0;
        double finishSeconds = 0;  // the movie's end: the frames still queued in ffmpeg encoded
    };
    auto run = [&](bool movie, bool png) {
        world->restoreState(start);
        std::unique_ptr<furrow::headless::FrameWorker> worker;
        if (movie) {
            furrow::headless::FrameWorkerSettings settings;
            settings.width = width;
            settings.height = height;
            settings.moviePath = "/tmp/furrow_bench_render.mp4";
            settings.ffmpeg = ffmpeg;
            settings.ffmpegLog = "/tmp/furrow_bench_render_ffmpeg.log";
            if (png) settings.pngFolder = "/tmp";
            worker = std::make_unique<furrow::headless::FrameWorker>(settings);
        }
        furrow::render::SnapshotSettings look;
        look.coloring = furrow::render::GrainColoring::speedLab;
        Timing timing;
        const auto t0 = clock_type::now();
        for (long long done = 0; done < steps; done += every) {
            world->step(every);
            if (worker) worker->submit(furrow::render::makeSnapshot(*world, look, furrow::render::defaultCamera(*world, aspect)),
                                       "furrow_bench_render_frame.png");
        }
        const auto stepped = clock_type::now();
        if (worker) worker->finish();
        const auto t1 = clock_type::now();
        timing.stepsPerSecond = static_cast<double>(steps) / seconds(t0, t1);
        timing.finishSeconds = seconds(stepped, t1);
        return timing;
    };
    auto median = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        const size_t n = v.size();
        return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
    };
    std::vector<double> plain, movie, both, movieSlowdown, bothSlowdown, movieFinish, bothFinish;
    for (int r = 0; r < repeat; ++r) {
        const Timing p = run(false, false), m = run(true, false), b = run(true, true);
        plain.push_back(p.stepsPerSecond);
        movie.push_back(m.stepsPerSecond);
        both.push_back(b.stepsPerSecond);
        movieSlowdown.push_back(100 * (1 - m.stepsPerSecond / p.stepsPerSecond));
        bothSlowdown.push_back(100 * (1 - b.stepsPerSecond / p.stepsPerSecond));
        movieFinish.push_back(m.finishSeconds);
        bothFinish.push_back(b.finishSeconds);
        std::printf("  round %d: no frames %.1f, movie %.1f (%.1f %%, finish %.2f s), movie + PNG %.1f steps/s (%.1f %%, finish %.2f s)\n",
                    r + 1, p.stepsPerSecond, m.stepsPerSecond, movieSlowdown.back(), m.finishSeconds, b.stepsPerSecond,
                    bothSlowdown.back(), b.finishSeconds);
    }
    std::printf("simulation, %lld steps, a frame every %lld steps (%lld frames), %d threads, medians of %d rounds:\n", steps,
                every, (steps + every - 1) / every, scene.params.numerics.threads, repeat);
    std::printf("  no frames        %.1f steps/s\n", median(plain));
    std::printf("  movie            %.1f steps/s (slowdown %.1f %%; finishing the movie %.2f s)\n", median(movie),
                median(movieSlowdown), median(movieFinish));
    std::printf("  movie + PNG      %.1f steps/s (slowdown %.1f %%; finishing the movie %.2f s)\n", median(both),
                median(bothSlowdown), median(bothFinish));
    return 0;
}
