// furrow — step throughput on the paper's scene (Percier et al. 2011, Sec. III):
// 20 000 disks, L = 500 d, y0 ≈ 40 d, plow at alpha = 45°, v = 4 sqrt(gd), tip 3 d below the surface,
// measured after the mound has formed; the same bed without the plow; and the pair kernel alone on the
// mound state (BM_PairKernelDouble / BM_PairKernelFloat: items are listed pairs).
//
// The prepared states are cached (FURROW_BENCH_CACHE, default ./bench-cache) because preparing them
// takes minutes: delete the folder to rebuild them. Reports particle-steps per second.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "bed_file.h"
#include "paper_scene.h"
#include "furrow/world.h"

namespace {

furrow::SceneParams paperScene() {
    furrow::SceneParams scene = furrow::bench::paperScene();
    scene.numerics.threads = 2;  // preparing the cached states
    return scene;
}

std::string cacheDir() {
    const char* env = std::getenv("FURROW_BENCH_CACHE");
    return env ? env : "bench-cache";
}

void report(double done, const std::string& status) {
    std::fprintf(stderr, "\r  %3.0f%% %s        ", 100 * done, status.c_str());
}

/// The settled bed (no plow) and the plowed state with a formed mound, from the cache or made now.
furrow::State preparedState(bool withPlow) {
    std::filesystem::create_directories(cacheDir());
    const std::string bedPath = cacheDir() + "/paper_bed.state";
    const std::string plowPath = cacheDir() + "/paper_plow.state";
    if (!std::filesystem::exists(bedPath)) {
        std::fprintf(stderr, "bench: preparing the paper bed (20 000 grains; cached in %s)\n", bedPath.c_str());
        furrow::World world(paperScene());
        world.prepareBed(report);
        std::fprintf(stderr, "\n");
        furrow::saveState(world.captureState(), bedPath);
    }
    if (!withPlow) return furrow::loadState(bedPath);
    if (!std::filesystem::exists(plowPath)) {
        std::fprintf(stderr, "bench: plowing until the mound has formed (cached in %s)\n", plowPath.c_str());
        furrow::World world(paperScene());
        world.restoreState(furrow::loadState(bedPath));
        world.placePlow();
        // Lower the blade, then travel 60 d with the tip held: the mound is formed by then.
        while (world.state().plow.phase == furrow::PlowPhase::lowering) world.step(1000);
        const double holdStart = world.state().time;
        while (world.state().time < holdStart + 60.0 / 4.0) {
            world.step(2000);
            const auto& o = world.observables();
            std::fprintf(stderr, "\r  t = %.1f drag %.1f lift %.1f M %.0f   ", o.time, o.dragForce, o.liftForce,
                         o.plowedMassMomentum);
        }
        std::fprintf(stderr, "\n");
        furrow::saveState(world.captureState(), plowPath);
    }
    return furrow::loadState(plowPath);
}

/// The share of the parallel loops between two counts that the pool ran on the stepping thread alone
/// (threads > 1: its tuner found that faster on this machine, at that time; 0 on one thread).
double soloShare(const furrow::World::LoopCounts& before, const furrow::World::LoopCounts& after) {
    const double solo = static_cast<double>(after.solo - before.solo);
    const double all = solo + static_cast<double>(after.parallel - before.parallel);
    return all > 0 ? solo / all : 0.0;
}

void stepBenchmark(benchmark::State& bench, bool withPlow,
                   furrow::Precision precision = furrow::Precision::doublePrecision) {
    static std::map<bool, furrow::State> cache;
    if (!cache.count(withPlow)) cache[withPlow] = preparedState(withPlow);
    furrow::SceneParams scene = paperScene();
    scene.plow.enabled = withPlow;
    scene.numerics.precision = precision;
    scene.numerics.threads = static_cast<int>(bench.range(0));
    furrow::World world(scene);
    world.restoreState(cache[withPlow]);
    world.step(200);  // warm up: list built, caches hot
    const furrow::World::LoopCounts warm = world.loopCounts();
    for (auto _ : bench) world.step(100);
    const double grains = world.state().grainCount;
    bench.SetItemsProcessed(static_cast<std::int64_t>(bench.iterations() * 100 * grains));
    bench.counters["grains"] = grains;
    bench.counters["contacts"] = static_cast<double>(world.observables().contactCount);
    bench.counters["solo_loops"] = soloShare(warm, world.loopCounts());
}

void BM_StepPaperPlow(benchmark::State& bench) { stepBenchmark(bench, true); }
/// The same run with [numerics] precision = "float": the pair kernel eight pairs per AVX2 instruction
/// (sixteen per AVX-512 instruction where the CPU has it).
void BM_StepPaperPlowFloat(benchmark::State& bench) { stepBenchmark(bench, true, furrow::Precision::singlePrecision); }
void BM_StepBedOnly(benchmark::State& bench) { stepBenchmark(bench, false); }

/// The pair kernel alone (World::evaluatePairForces: the contact law over the Verlet list, as a step's
/// pair stage runs it) on the paper-plow mound state, one thread: items are listed pairs (in contact or
/// not), so the two rows give the law's pairs per second four doubles wide (Double4) and eight floats
/// wide (Float8, with its pass rounding r, 1/r, v and spin to float).
void pairKernelBenchmark(benchmark::State& bench, furrow::Precision precision) {
    static const furrow::State start = preparedState(true);
    furrow::SceneParams scene = paperScene();
    scene.numerics.precision = precision;
    scene.numerics.threads = 1;
    furrow::World world(scene);
    world.restoreState(start);
    world.step(200);  // the list built, as in the step rows
    std::int64_t pairs = 0;
    for (auto _ : bench) pairs = world.evaluatePairForces();
    bench.SetItemsProcessed(bench.iterations() * pairs);
    bench.counters["pairs"] = static_cast<double>(pairs);
    bench.counters["contacts"] = static_cast<double>(world.observables().contactCount);
}

void BM_PairKernelDouble(benchmark::State& bench) { pairKernelBenchmark(bench, furrow::Precision::doublePrecision); }
void BM_PairKernelFloat(benchmark::State& bench) { pairKernelBenchmark(bench, furrow::Precision::singlePrecision); }

/// The paper scene with numerics.activity = "adaptive": the default thresholds, or those of
/// FURROW_SLEEP_SPEED and the others (bench/paper_scene.h) for measuring them.
furrow::SceneParams adaptiveScene() {
    furrow::SceneParams scene = paperScene();
    scene.numerics.activity = furrow::ActivityMode::adaptive;
    furrow::bench::applyActivityOverrides(scene.numerics);
    return scene;
}

/// The mound state run with numerics.activity = "adaptive" for three hold times, so the still part of
/// the bed has fallen asleep (made once per process, from the same cached mound state).
const furrow::State& adaptiveMoundState() {
    static const furrow::State state = [] {
        const furrow::SceneParams scene = adaptiveScene();
        furrow::World world(scene);
        world.restoreState(preparedState(true));
        const auto steps = static_cast<std::int64_t>(std::ceil(3 * scene.numerics.sleepTime / world.model().timeStep));
        std::fprintf(stderr, "bench: %lld adaptive steps from the mound state (the still bed falls asleep)\n",
                     static_cast<long long>(steps));
        world.step(steps);
        std::fprintf(stderr, "bench: awake fraction %.3f (sleep_speed %g)\n", world.observables().awakeFraction,
                     scene.numerics.sleepSpeed);
        return world.captureState();
    }();
    return state;
}

/// The adaptive rows' timed segment: this many iterations of 100 steps from the restored state.
constexpr std::int64_t kAdaptiveSegment = 30;

/// BM_StepPaperPlow with adaptive activity: items are all 20 000 grains times the steps, as there, so
/// the ratio of the two is the speed-up a user sees. The mound moves on and the awake region with it,
/// so every row times the same work: segments of 3000 steps, each from the restored state (restore and
/// the 200 warm-up steps outside the timing), a fixed number of them (the rows' and repetitions'
/// workloads and awake fractions are then the same, whatever the speed).
void BM_StepPaperPlowAdaptive(benchmark::State& bench) {
    const furrow::State& start = adaptiveMoundState();
    furrow::SceneParams scene = adaptiveScene();
    scene.numerics.threads = static_cast<int>(bench.range(0));
    furrow::World world(scene);
    std::int64_t done = 0;
    double awake = 0;  // the mean over the timed iterations' last steps
    for (auto _ : bench) {
        if (done % kAdaptiveSegment == 0) {
            bench.PauseTiming();
            world.restoreState(start);
            world.step(200);
            bench.ResumeTiming();
        }
        world.step(100);
        awake += world.observables().awakeFraction;
        ++done;
    }
    const double grains = world.state().grainCount;
    bench.SetItemsProcessed(static_cast<std::int64_t>(bench.iterations() * 100 * grains));
    bench.counters["grains"] = grains;
    bench.counters["awake_fraction"] = done > 0 ? awake / static_cast<double>(done) : 0.0;
    bench.counters["solo_loops"] = soloShare({}, world.loopCounts());  // (with the untimed restores and warm-ups)
}

}  // namespace

BENCHMARK(BM_StepPaperPlow)->Arg(1)->Arg(2)->ArgName("threads")->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_StepPaperPlowFloat)->Arg(1)->Arg(2)->ArgName("threads")->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_StepPaperPlowAdaptive)->Arg(1)->Arg(2)->ArgName("threads")->Unit(benchmark::kMillisecond)->Iterations(5 * kAdaptiveSegment)->UseRealTime();
BENCHMARK(BM_StepBedOnly)->Arg(1)->Arg(2)->ArgName("threads")->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_PairKernelDouble)->Unit(benchmark::kMicrosecond)->MinTime(2.0);
BENCHMARK(BM_PairKernelFloat)->Unit(benchmark::kMicrosecond)->MinTime(2.0);

BENCHMARK_MAIN();
