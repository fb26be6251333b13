// furrow tests — the pair kernel's instruction sets (furrow/simd.h): the AVX-512 kernel gives the same bits
// as the AVX2 one (whole plowing runs hashed, both precisions, both tangential models, 1 and 2 threads; a
// wide bed for the one-thread gather's line ring),
// and FURROW_SIMD picks the path or says what is wrong with its value.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "furrow/simd.h"
#include "furrow/world.h"
#include "test_support.h"

namespace furrow {
namespace {

/// Sets FURROW_SIMD for the scope (unset: nullptr), restoring what was there.
class SimdOverride {
public:
    explicit SimdOverride(const char* value) {
        if (const char* old = std::getenv("FURROW_SIMD")) saved_ = old, hadValue_ = true;
        if (value) setenv("FURROW_SIMD", value, 1);
        else unsetenv("FURROW_SIMD");
    }
    ~SimdOverride() {
        if (hadValue_) setenv("FURROW_SIMD", saved_.c_str(), 1);
        else unsetenv("FURROW_SIMD");
    }

private:
    std::string saved_;
    bool hadValue_ = false;
};

/// The tests' scene: 400 grains in two chunks and a blade lowered quickly into them.
SceneParams bladeScene() {
    SceneParams scene = testing::smallPlowScene(400, 25.0, 6.0, 1.5);
    scene.plow.loweringSpeed = 2.0;
    scene.plow.startClearance = 0.2;
    return scene;
}

/// A plowed bed (blade, frozen floor, 400 grains in two chunks whose pair counts are no multiple of 8 or
/// 16, so the runs' four-lane blocks and one-lane tails take part), prepared once per tangential model.
State plowedBed(TangentialModel model) {
    SceneParams scene = bladeScene();
    scene.material.tangentialModel = model;
    World world(scene);
    world.prepareBed();
    world.placePlow();
    world.step(4000);  // the blade in the bed: its pairs take part
    return world.captureState();
}

std::uint64_t runHash(const State& start, TangentialModel model, Precision precision, int threads, const char* simd,
                      SimdPath expected) {
    SimdOverride path(simd);
    SceneParams scene = bladeScene();
    scene.material.tangentialModel = model;
    scene.numerics.precision = precision;
    scene.numerics.threads = threads;
    World world(scene);
    EXPECT_EQ(world.simdPath(), expected) << simd;
    world.restoreState(start);
    world.step(1500);
    EXPECT_GT(world.state().ledger.injectedWork, start.ledger.injectedWork + 1.0) << "the blade did no work";
    return stateHash(world.state());
}

TEST(SimdPath, Avx512GivesTheSameBitsAsAvx2) {
    if (!simdPathAvailable(SimdPath::avx512))
        GTEST_SKIP() << "this CPU (or build) has no AVX-512 (avx512f, avx512dq, avx512vl): only the AVX2 kernel runs here";
    for (TangentialModel model : {TangentialModel::regularizedCoulomb, TangentialModel::spring}) {
        const State start = plowedBed(model);
        for (Precision precision : {Precision::doublePrecision, Precision::singlePrecision}) {
            const std::uint64_t avx2 = runHash(start, model, precision, 1, "avx2", SimdPath::avx2);
            const std::uint64_t avx512 = runHash(start, model, precision, 1, "avx512", SimdPath::avx512);
            const std::uint64_t avx512TwoThreads = runHash(start, model, precision, 2, nullptr, SimdPath::avx512);
            const std::string what = std::string(model == TangentialModel::spring ? "spring" : "regularized") + ", " +
                                     (precision == Precision::singlePrecision ? "float" : "double");
            EXPECT_EQ(avx2, avx512) << what;
            EXPECT_EQ(avx2, avx512TwoThreads) << what << ", 2 threads";
            EXPECT_NE(avx2, stateHash(start)) << what << ": the run moved nothing";
        }
    }
}

/// On one thread the AVX-512 double kernel hands the gather each pair's terms as a cache line in a ring
/// sized at each list build for the lines live at once (GatherRecords): a bed of many chunks, whose
/// pairs outnumber the ring's lines several times over (2400 grains, ten chunks, ~6000 pairs, a ring of
/// 2048 lines), so lines are overwritten while others wait for their partner's gather. The same bits as
/// the AVX2 kernel's two loops, through list builds (each one sizes the ring again).
TEST(SimdPath, Avx512GatherLinesGiveTheSameBitsOnAWideBed) {
    if (!simdPathAvailable(SimdPath::avx512))
        GTEST_SKIP() << "this CPU (or build) has no AVX-512 (avx512f, avx512dq, avx512vl): only the AVX2 kernel runs here";
    SceneParams scene = testing::smallPlowScene(2400, 150.0, 6.0, 1.5);
    scene.plow.loweringSpeed = 2.0;
    scene.plow.startClearance = 0.2;
    State start;
    {
        World world(scene);
        world.prepareBed();
        world.placePlow();
        world.step(2000);  // the blade in the bed
        start = world.captureState();
    }
    auto run = [&](const char* simd, SimdPath expected) {
        SimdOverride path(simd);
        World world(scene);
        EXPECT_EQ(world.simdPath(), expected) << simd;
        world.restoreState(start);
        const std::int64_t builds = world.captureState().listBuilds;
        world.step(1000);
        EXPECT_GT(world.captureState().listBuilds, builds + 1) << "the run rebuilt its list too seldom to test the ring's sizing";
        return stateHash(world.state());
    };
    const std::uint64_t avx2 = run("avx2", SimdPath::avx2);
    EXPECT_EQ(avx2, run("avx512", SimdPath::avx512));
    EXPECT_NE(avx2, stateHash(start)) << "the run moved nothing";
}

/// Adaptive activity (regularized Coulomb): the AVX-512 kernel skips eight- or sixteen-lane blocks of sleeping
/// pairs where the AVX2 kernel skips four- or eight-lane ones, and evaluates again the sleeping pairs that
/// share a block with an awake one: the same bits, with a settled bed asleep and the blade waking it. The
/// pair stage's sums (elastic energy, contacts, the largest overlap) count awake lanes only (the sleeping
/// pairs' are cached): they are compared too, since a wrong sum need not reach the state.
struct AdaptiveRun {
    std::uint64_t hash = 0;
    double leastAwake = 1;
    std::vector<double> elastic, maxOverlap, residual;
    std::vector<std::int64_t> contacts;
};

AdaptiveRun adaptiveRun(const State& bed, Precision precision, int threads, const char* simd, SimdPath expected) {
    SimdOverride path(simd);
    SceneParams scene = bladeScene();
    scene.numerics.precision = precision;
    scene.numerics.threads = threads;
    scene.numerics.activity = ActivityMode::adaptive;
    scene.numerics.sleepTime = 0.1;  // grains fall asleep within the run
    World world(scene);
    EXPECT_EQ(world.simdPath(), expected) << simd;
    world.restoreState(bed);
    world.placePlow();  // the blade comes down into a settled bed that falls asleep around it
    AdaptiveRun run;
    for (int call = 0; call < 6; ++call) {
        world.step(500);
        const Observables& o = world.observables();
        run.leastAwake = std::min(run.leastAwake, o.awakeFraction);
        run.elastic.push_back(o.elastic);
        run.maxOverlap.push_back(o.maxOverlapFraction);
        run.residual.push_back(o.energyResidual);
        run.contacts.push_back(o.contactCount);
    }
    run.hash = stateHash(world.state());
    return run;
}

void expectSameRun(const AdaptiveRun& a, const AdaptiveRun& b, const std::string& what) {
    EXPECT_EQ(a.hash, b.hash) << what;
    EXPECT_EQ(a.leastAwake, b.leastAwake) << what;
    EXPECT_EQ(a.elastic, b.elastic) << what << ": elastic energy";
    EXPECT_EQ(a.maxOverlap, b.maxOverlap) << what << ": largest overlap";
    EXPECT_EQ(a.residual, b.residual) << what << ": ledger residual";
    EXPECT_EQ(a.contacts, b.contacts) << what << ": contacts";
}

TEST(SimdPath, Avx512GivesTheSameBitsAsAvx2WithSleepingGrains) {
    if (!simdPathAvailable(SimdPath::avx512))
        GTEST_SKIP() << "this CPU (or build) has no AVX-512 (avx512f, avx512dq, avx512vl): only the AVX2 kernel runs here";
    World preparer(testing::smallPlowScene(400, 25.0, 6.0, 1.5));
    preparer.prepareBed();
    const State bed = preparer.captureState();
    for (Precision precision : {Precision::doublePrecision, Precision::singlePrecision}) {
        const std::string what = precision == Precision::singlePrecision ? "float" : "double";
        const AdaptiveRun avx2 = adaptiveRun(bed, precision, 1, "avx2", SimdPath::avx2);
        EXPECT_LT(avx2.leastAwake, 0.9) << what << ": too few grains fell asleep for the test to mean anything";
        EXPECT_GT(avx2.leastAwake, 0.0) << what;
        expectSameRun(avx2, adaptiveRun(bed, precision, 1, "avx512", SimdPath::avx512), what);
        expectSameRun(avx2, adaptiveRun(bed, precision, 2, nullptr, SimdPath::avx512), what + ", 2 threads");
    }
}

TEST(SimdPath, WidestAvailableUnlessOverridden) {
    SimdOverride unset(nullptr);
    const SimdPath widest = selectSimdPath();
    EXPECT_TRUE(simdPathAvailable(widest));
    if (simdPathAvailable(SimdPath::avx512)) {
        EXPECT_EQ(widest, SimdPath::avx512);
    }
    {
        SimdOverride automatic("auto");
        EXPECT_EQ(selectSimdPath(), widest);
    }
    if (simdPathAvailable(SimdPath::avx2)) {
        SimdOverride avx2("avx2");
        EXPECT_EQ(selectSimdPath(), SimdPath::avx2);
        EXPECT_STREQ(simdPathName(selectSimdPath()), "avx2");
    }
}

TEST(SimdPath, BadOverrideNamesTheFix) {
    SimdOverride bad("sse9");
    try {
        selectSimdPath();
        FAIL() << "FURROW_SIMD=sse9 accepted";
    } catch (const std::invalid_argument& error) {
        const std::string message = error.what();
        EXPECT_NE(message.find("FURROW_SIMD=sse9"), std::string::npos) << message;
        EXPECT_NE(message.find("auto, avx2 or avx512"), std::string::npos) << message;
    }
    if (!simdPathAvailable(SimdPath::avx512)) {
        SimdOverride missing("avx512");
        EXPECT_THROW(selectSimdPath(), std::invalid_argument);
    }
}

}  // namespace
}  // namespace furrow
