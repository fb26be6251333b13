// furrow tests — the app's worker/UI handoff (triple buffer), the command queue and the worker's
// contract: commands apply at step boundaries, exactly; the UI never waits for a step. Run these under
// ThreadSanitizer too (cmake --preset tsan; ctest -R SimWorker).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "command.h"
#include "sim_worker.h"
#include "sim_worker_support.h"
#include "test_support.h"

namespace furrow::app {
namespace {

using namespace std::chrono_literals;

struct Payload {
    std::uint64_t sequence = 0;
    std::vector<std::uint64_t> copies;  ///< every entry equals sequence in a complete value
};

TEST(TripleBuffer, ReaderSeesOnlyCompleteIncreasingValues) {
    TripleBuffer<Payload> buffer;
    constexpr std::uint64_t kValues = 20000;
    std::atomic<bool> done{false};
    std::thread writer([&] {
        for (std::uint64_t k = 1; k <= kValues; ++k) {
            Payload& p = buffer.back();
            p.sequence = k;
            p.copies.assign(64, k);
            buffer.publish();
        }
        done = true;
    });
    std::uint64_t last = 0, seen = 0;
    for (;;) {
        const bool finished = done.load();
        if (buffer.update()) {
            const Payload& p = buffer.front();
            ASSERT_GT(p.sequence, last);
            ASSERT_EQ(p.copies.size(), 64u);
            for (auto c : p.copies) ASSERT_EQ(c, p.sequence);
            last = p.sequence;
            ++seen;
        } else if (finished) {
            break;  // everything was published before `finished` was read, and nothing is fresh
        }
    }
    writer.join();
    EXPECT_EQ(last, kValues);  // the last value is never lost
    EXPECT_GT(seen, 0u);
}

TEST(TripleBuffer, UpdateIsFalseWithoutANewValue) {
    TripleBuffer<int> buffer;
    EXPECT_FALSE(buffer.update());
    buffer.back() = 7;
    buffer.publish();
    EXPECT_TRUE(buffer.update());
    EXPECT_EQ(buffer.front(), 7);
    EXPECT_FALSE(buffer.update());
    buffer.back() = 8;
    buffer.publish();
    buffer.back() = 9;
    buffer.publish();
    EXPECT_TRUE(buffer.update());
    EXPECT_EQ(buffer.front(), 9);  // latest wins
}

TEST(CommandQueue, KeepsOrderAcrossProducers) {
    CommandQueue queue;
    constexpr int kPerProducer = 2000;
    std::vector<std::thread> producers;
    for (int p = 0; p < 3; ++p)
        producers.emplace_back([&queue, p] {
            for (int k = 0; k < kPerProducer; ++k) queue.push(command::Step{p * kPerProducer + k});
        });
    std::vector<Command> batch;
    std::vector<std::int64_t> last(3, -1);
    int received = 0;
    while (received < 3 * kPerProducer) {
        queue.waitFor(0.01);
        queue.drain(batch);
        for (const auto& c : batch) {
            const auto steps = std::get<command::Step>(c).steps;
            const auto producer = static_cast<std::size_t>(steps / kPerProducer);
            EXPECT_GT(steps, last[producer]);  // each producer's commands arrive in order
            last[producer] = steps;
            ++received;
        }
    }
    for (auto& t : producers) t.join();
    EXPECT_EQ(received, 3 * kPerProducer);
}

TEST(SampleHistory, StaysBoundedAndEvenlySpaced) {
    SampleHistory history;
    Observables o;
    for (int k = 0; k < 5 * static_cast<int>(SampleHistory::kCapacity); ++k) {
        o.time = k;
        history.add(o);
    }
    ASSERT_LT(history.size(), SampleHistory::kCapacity);
    ASSERT_GT(history.size(), SampleHistory::kCapacity / 4);
    const double spacing = history.time[1] - history.time[0];
    for (std::size_t i = 1; i < history.size(); ++i) ASSERT_DOUBLE_EQ(history.time[i] - history.time[i - 1], spacing);
    EXPECT_DOUBLE_EQ(spacing, static_cast<double>(history.stride));
}

SceneParams workerScene() {
    SceneParams scene = testing::smallPlowScene(150, 20.0, 5.0, 1.0);
    scene.plow.loweringSpeed = 2.0;
    scene.numerics.threads = 1;
    return scene;
}

using testing::waitForFrame;

TEST(SimWorker, StepCommandAdvancesExactlyThatManySteps) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    settings.startPaused = true;
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    const std::int64_t before = worker.frame().snapshot.step;
    worker.send(command::Step{37});
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.snapshot.step >= before + 37; }));
    std::this_thread::sleep_for(50ms);
    worker.fetch();
    EXPECT_EQ(worker.frame().snapshot.step, before + 37);
    EXPECT_EQ(worker.frame().status.phase, SimPhase::paused);
}

TEST(SimWorker, PlowSpeedChangesAtAStepBoundary) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    settings.startPaused = true;
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    PlowControls plow = worker.frame().status.plow;
    plow.speed = 1.5;
    worker.send(command::SetPlow{plow});
    worker.send(command::Step{100});
    const std::int64_t before = worker.frame().snapshot.step;
    const double tipBefore = worker.frame().snapshot.plowTipX;
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.snapshot.step == before + 100; }));
    const double dt = worker.frame().status.timeStep;
    // 100 steps at the new speed; tolerance: rounding of the running sum.
    EXPECT_NEAR(worker.frame().snapshot.plowTipX - tipBefore, 1.5 * 100 * dt, 1e-9);
    EXPECT_EQ(worker.frame().status.scene.plow.speed, 1.5);
}

/// Each live change of a steady-state setting starts a new setting in the history; samples carry it.
TEST(SimWorker, LiveChangesStartNewSettingsInTheHistory) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    settings.startPaused = true;
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    worker.send(command::Step{100});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.history.size() >= 5 && f.status.phase == SimPhase::paused; }));
    PlowControls plow = worker.frame().status.plow;
    plow.tipDepth += 0.5;
    worker.send(command::SetPlow{plow});
    plow.tipDepth += 0.25;  // a second move before any sample: the same new setting
    worker.send(command::SetPlow{plow});
    const std::size_t before = worker.frame().history.size();
    worker.send(command::Step{100});
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.history.size() >= before + 5 && f.status.phase == SimPhase::paused; }));
    const auto& h = worker.frame().history;
    ASSERT_EQ(h.settings.size(), 2u);
    EXPECT_NE(h.settings[1].find("depth"), std::string::npos) << h.settings[1];
    EXPECT_EQ(h.setting.front(), 0);
    EXPECT_EQ(h.setting.back(), 1);
    EXPECT_EQ(h.setting.size(), h.time.size());
}

TEST(SimWorker, RunsFreelyThenPausesAndResets) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) {
        return f.status.phase == SimPhase::running && f.history.size() >= 5;
    }));
    worker.send(command::SetPaused{true});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    const std::int64_t pausedAt = worker.frame().snapshot.step;
    std::this_thread::sleep_for(100ms);
    while (worker.fetch()) {
    }
    EXPECT_EQ(worker.frame().snapshot.step, pausedAt);  // nothing steps while paused
    worker.send(command::Reset{});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.snapshot.step == 0 && f.history.size() == 0; }));
}

/// The blade's angle from its first and last disks (unit: degrees).
double bladeAngle(const render::RenderSnapshot& snapshot) {
    const double dx = snapshot.plowX.back() - snapshot.plowX.front();
    const double dy = snapshot.plowY.back() - snapshot.plowY.front();
    return std::atan2(dy, dx) * 180.0 / std::numbers::pi;
}

TEST(SimWorker, NewAngleOfAttackIsReachedGradually) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    settings.startPaused = true;
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    const double start = worker.frame().status.scene.plow.angleOfAttack;
    const double dt = worker.frame().status.timeStep;
    PlowControls plow = worker.frame().status.plow;
    plow.angleOfAttack = start + 15.0;
    worker.send(command::SetPlow{plow});
    // One chunk (the sample interval): the blade turns by the turning rate times the chunk's time only.
    const std::int64_t chunk = settings.sampleInterval;
    std::int64_t target = worker.frame().snapshot.step + chunk;
    worker.send(command::Step{chunk});
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.snapshot.step == target; }));
    const double turnRate = 20.0;  // degrees per sqrt(d / g), the worker's kTurnRate
    const double turned = worker.frame().status.scene.plow.angleOfAttack - start;
    EXPECT_NEAR(turned, turnRate * chunk * dt, 1e-9);
    ASSERT_LT(turned, 15.0);
    EXPECT_NEAR(bladeAngle(worker.frame().snapshot), start + turned, 1e-4);  // floats in the snapshot
    // Enough chunks to get there, and some more: it stops at the target.
    const auto chunks = static_cast<std::int64_t>(std::ceil(15.0 / (turnRate * chunk * dt))) + 3;
    target += chunks * chunk;
    worker.send(command::Step{chunks * chunk});
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.snapshot.step == target; }));
    EXPECT_EQ(worker.frame().status.scene.plow.angleOfAttack, start + 15.0);
    EXPECT_NEAR(bladeAngle(worker.frame().snapshot), start + 15.0, 1e-4);
    EXPECT_TRUE(worker.frame().status.message.empty()) << worker.frame().status.message;
}

TEST(SimWorker, ShallowerTipDepthRaisesThePlowAndHoldsIt) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.plowAtDepth; }));
    worker.send(command::SetPaused{true});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    const SimStatus held = worker.frame().status;
    const double tipBefore = worker.frame().snapshot.plowTipY;
    const double depth = held.scene.plow.tipDepth;
    const double surface = tipBefore + depth;  // the tip holds at the surface minus the depth
    const double dt = held.timeStep, loweringSpeed = held.scene.plow.loweringSpeed;
    PlowControls plow = held.plow;
    plow.tipDepth = depth - 1.0;
    worker.send(command::SetPlow{plow});
    // Half way up at the lowering speed: still rising.
    const auto halfWay = static_cast<std::int64_t>(0.5 / (loweringSpeed * dt));
    std::int64_t target = worker.frame().snapshot.step + halfWay;
    worker.send(command::Step{halfWay});
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.snapshot.step == target; }));
    EXPECT_NEAR(worker.frame().snapshot.plowTipY - tipBefore, halfWay * loweringSpeed * dt, 1e-9);
    EXPECT_FALSE(worker.frame().status.plowAtDepth);
    // Past the new depth by as long again: it stopped there.
    target += 2 * halfWay;
    worker.send(command::Step{2 * halfWay});
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.snapshot.step == target; }));
    EXPECT_NEAR(worker.frame().snapshot.plowTipY, surface - (depth - 1.0), 1e-9);
    EXPECT_TRUE(worker.frame().status.plowAtDepth);
    EXPECT_EQ(worker.frame().status.scene.plow.tipDepth, depth - 1.0);
}

TEST(SimWorker, RejectedMaterialKeepsTheWorldAndSaysWhy) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    settings.startPaused = true;
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    MaterialParams material = worker.frame().status.scene.material;
    material.friction = -1;
    worker.send(command::SetMaterial{material});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return !f.status.message.empty(); }));
    EXPECT_NE(worker.frame().status.message.find("friction"), std::string::npos) << worker.frame().status.message;
    EXPECT_EQ(worker.frame().status.scene.material.friction, settings.scene.material.friction);
}

/// Keeps the recorded frames' times; throws on the submit of frame failOn (if >= 0).
class FakeRecorder : public FrameRecorder {
public:
    explicit FakeRecorder(int failOn = -1) : failOn_(failOn) {}
    void submit(render::RenderSnapshot snapshot, int index) override {
        if (index == failOn_) throw std::runtime_error("disk full");
        std::lock_guard lock(mutex_);
        EXPECT_EQ(index, static_cast<int>(times_.size()));
        times_.push_back(snapshot.time);
    }
    void finish() override {
        std::lock_guard lock(mutex_);
        ++finishes_;
    }
    std::string destination() const override { return "fake/"; }
    std::vector<double> times() const {
        std::lock_guard lock(mutex_);
        return times_;
    }
    int finishes() const {
        std::lock_guard lock(mutex_);
        return finishes_;
    }

private:
    mutable std::mutex mutex_;  // written on the worker thread, read on the test's
    std::vector<double> times_;
    int finishes_ = 0;
    int failOn_;
};

TEST(SimWorker, RecordsAFrameEveryOneOverFramesPerTime) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    settings.startPaused = true;
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    const double dt = worker.frame().status.timeStep, startTime = worker.frame().snapshot.time;
    const std::int64_t start = worker.frame().snapshot.step;
    auto recorder = std::make_shared<FakeRecorder>();
    RecordRequest request;
    request.recorder = recorder;
    request.framesPerTime = 1.0 / (12.2 * dt);  // frame k at step start + round(12.2 k), never half way
    worker.send(command::StartRecording{request});
    worker.send(command::Step{200});
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.snapshot.step == start + 200; }));
    const auto firstTimes = recorder->times();
    ASSERT_EQ(firstTimes.size(), 17u);  // k = 0 .. 16 (step 195)
    for (std::size_t k = 0; k < firstTimes.size(); ++k)  // tolerance: rounding of the running time
        EXPECT_NEAR(firstTimes[k], startTime + std::round(12.2 * k) * dt, 1e-9) << "frame " << k;
    EXPECT_EQ(worker.frame().status.recordedFrames, 17);
    EXPECT_EQ(worker.frame().status.recordMessage, "recording to fake/: 17 frames");
    // A shorter dt from here: the frames keep their spacing in time.
    worker.send(command::SetTimeStepOverTau{0.8 * settings.scene.numerics.timeStepOverTau});
    worker.send(command::Step{200});
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.snapshot.step == start + 400; }));
    worker.send(command::StopRecording{});
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return !f.status.recording; }));
    const auto times = recorder->times();
    ASSERT_GT(times.size(), 17u + 12u);  // 200 steps of 0.8 dt: 13 frames
    EXPECT_EQ(times.front(), startTime);
    // Each frame on the step nearest its time: consecutive ones 1 / framesPerTime apart within a step.
    for (std::size_t k = 1; k < times.size(); ++k)
        EXPECT_NEAR(times[k] - times[k - 1], 1.0 / request.framesPerTime, dt) << "frame " << k;
    EXPECT_EQ(worker.frame().status.recordMessage, "recorded " + std::to_string(times.size()) + " frames to fake/");
    EXPECT_EQ(recorder->finishes(), 1);
}

TEST(SimWorker, FailingRecorderStopsTheRecordingNotTheSimulation) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::running; }));
    auto recorder = std::make_shared<FakeRecorder>(2);  // the 3rd frame fails
    RecordRequest request;
    request.recorder = recorder;
    request.framesPerTime = 1.0 / (5 * worker.frame().status.timeStep);
    worker.send(command::StartRecording{request});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) {
        return !f.status.recording && f.status.recordMessage.find("disk full") != std::string::npos;
    }));
    EXPECT_EQ(worker.frame().status.recordedFrames, 2);
    EXPECT_EQ(worker.frame().status.phase, SimPhase::running);
    EXPECT_TRUE(worker.frame().status.message.empty()) << worker.frame().status.message;
    const std::int64_t failedAt = worker.frame().snapshot.step;
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.snapshot.step > failedAt + 100; }));
    EXPECT_EQ(recorder->times().size(), 2u);
    EXPECT_EQ(recorder->finishes(), 1);  // its files are closed all the same
}

TEST(SimWorker, EachRecordingIsFinishedOnce) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    settings.startPaused = true;
    auto worker = std::make_unique<SimWorker>(settings);
    ASSERT_TRUE(waitForFrame(*worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    const std::int64_t start = worker->frame().snapshot.step;
    auto stopped = std::make_shared<FakeRecorder>(), replaced = std::make_shared<FakeRecorder>(),
         untilReset = std::make_shared<FakeRecorder>(), untilShutdown = std::make_shared<FakeRecorder>();
    RecordRequest request;
    request.framesPerTime = 1.0 / (100 * worker->frame().status.timeStep);  // frame 1 after 100 steps
    request.recorder = stopped;
    worker->send(command::StartRecording{request});
    worker->send(command::Step{50});
    ASSERT_TRUE(waitForFrame(*worker, [&](const SimFrame& f) { return f.snapshot.step == start + 50; }));
    worker->send(command::StopRecording{});
    worker->send(command::StopRecording{});  // nothing left to stop
    request.recorder = replaced;
    worker->send(command::StartRecording{request});
    request.recorder = untilReset;
    worker->send(command::StartRecording{request});  // finishes the one before
    worker->send(command::Reset{});                  // ends this one
    ASSERT_TRUE(waitForFrame(*worker, [&](const SimFrame& f) { return f.snapshot.step == start; }));
    EXPECT_FALSE(worker->frame().status.recording);
    EXPECT_EQ(worker->frame().status.recordMessage, "recorded 1 frame to fake/");
    request.recorder = untilShutdown;
    worker->send(command::StartRecording{request});
    ASSERT_TRUE(waitForFrame(*worker, [](const SimFrame& f) { return f.status.recording; }));
    worker.reset();  // shutdown ends the last one
    for (const auto* recorder : {stopped.get(), replaced.get(), untilReset.get(), untilShutdown.get()}) {
        EXPECT_EQ(recorder->finishes(), 1);
        EXPECT_EQ(recorder->times().size(), 1u);  // frame 0 only: none ran 100 steps
    }
}

TEST(SimWorker, ClosesDuringPreparationAndWhileRunning) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    for (auto delay : {0ms, 20ms, 300ms}) {
        auto worker = std::make_unique<SimWorker>(settings);
        std::this_thread::sleep_for(delay);
        worker.reset();  // joins: the preparation is abandoned, or the loop ends at a step boundary
    }
    SUCCEED();
}

/// The history keeps timeseries.csv's columns by name, computed by the file's own column functions.
TEST(SampleHistory, ColumnsAreTimeseriesColumnsByName) {
    EXPECT_EQ(SampleHistory::columnNames(),
              (std::vector<std::string>{"time", "lift_force", "drag_force", "plowed_mass_area", "energy_residual", "plow_tip_y"}));
    Observables o;
    o.time = 1.5, o.liftForce = 2.5, o.dragForce = 3.5, o.plowedMassArea = 4.5, o.energyResidual = -0.25, o.plowTipY = 6.5;
    o.plowAtDepth = true;
    SampleHistory history;
    history.add(o);
    ASSERT_EQ(history.size(), 1u);
    EXPECT_EQ(history.atDepth[0], 1);
    EXPECT_EQ(history.time[0], 1.5);
    EXPECT_EQ(history.lift[0], 2.5);
    EXPECT_EQ(history.drag[0], 3.5);
    EXPECT_EQ(history.plowedMass[0], 4.5);
    EXPECT_EQ(history.energyResidual[0], -0.25);
    EXPECT_EQ(history.bladeHeight[0], 6.5);
}

/// A bed that cannot settle while a test waits (its preparation only ends at max_settle_time).
SceneParams endlessPreparation() {
    SceneParams scene = workerScene();
    scene.grains.count = 400;
    scene.preparation.settledKineticEnergy = 1e-300;
    scene.preparation.maxSettleTime = 1e7;
    return scene;
}

/// Loading another scene during a preparation cancels it at once (it went on to the end before,
/// issue 14 item 2): the new scene's bed is prepared and its plow placed. The progress never goes back
/// and a time left appears.
TEST(SimWorker, NewSceneCancelsAPreparation) {
    SimWorkerSettings settings;
    settings.scene = endlessPreparation();
    SimWorker worker(settings);
    double progress = 0;
    bool monotone = true;
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) {
        if (f.status.phase != SimPhase::preparing) return false;
        monotone = monotone && f.status.progress >= progress;
        progress = f.status.progress;
        return f.status.preparationSecondsLeft > 0;
    }));
    EXPECT_TRUE(monotone);
    SceneParams next = workerScene();
    next.grains.count = 120;
    worker.send(command::SetPaused{true});
    worker.send(command::NewScene{next, std::nullopt});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) {
        return f.status.phase == SimPhase::paused && f.status.grainCount == 120;
    })) << "the first preparation was not cancelled";
}

/// Reset during a preparation cancels it and says so; a second Reset prepares the bed again.
TEST(SimWorker, ResetCancelsAPreparationAndASecondOnePreparesAgain) {
    SimWorkerSettings settings;
    settings.scene = endlessPreparation();
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::preparing && f.status.progress > 0; }));
    worker.send(command::Reset{});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::failed; }));
    EXPECT_NE(worker.frame().status.message.find("bed preparation cancelled"), std::string::npos) << worker.frame().status.message;
    worker.send(command::Reset{});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::preparing; }));
}

/// A blow-up stops the run with the engine's whole message and what to do about it.
TEST(SimWorker, BlowUpMessageSaysWhatToDo) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    settings.scene.numerics.maxOverlapFraction = 1e-3;  // the falling grains' impacts pass it
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::failed; }));
    const std::string message = worker.frame().status.message;
    EXPECT_NE(message.find("the simulation blew up"), std::string::npos) << message;
    EXPECT_NE(message.find("lower dt/tau"), std::string::npos) << message;
}

/// What a user sees of a preparation: the fraction never goes back, and the time left follows the
/// mean rate so far (unknown at first).
TEST(PreparationProgress, NeverGoesBackAndEstimatesTimeLeft) {
    PreparationProgress p;
    EXPECT_EQ(p.update(0.01, 1.0), 0.01);
    EXPECT_EQ(p.secondsLeft(), -1);  // under 2 % done
    EXPECT_EQ(p.update(0.10, 1.0), 0.10);
    EXPECT_NEAR(p.secondsLeft(), 9.0, 1e-12);
    EXPECT_EQ(p.update(0.06, 2.0), 0.10);  // the engine's estimate went back (63 -> 61 % in furrow run)
    EXPECT_NEAR(p.secondsLeft(), 18.0, 1e-12);
    EXPECT_EQ(p.update(0.5, 4.0), 0.5);
    EXPECT_NEAR(p.secondsLeft(), 4.0, 1e-12);
    EXPECT_EQ(timeLeftText(-1), "");
    EXPECT_EQ(timeLeftText(12.2), " (about 12 s left)");
    EXPECT_EQ(timeLeftText(300), " (about 5 min left)");
}

/// The app's heatmap controls reach the picture: a held colour range, a colour map and a linear
/// scale chosen in the View panel are the snapshot's, and the number of samples averaged is reported.
TEST(SimWorker, HeatmapRangeMapAndScaleFollowTheView) {
    SimWorkerSettings settings;
    settings.scene = workerScene();
    settings.startPaused = true;
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    ViewRequest view;
    view.field = findFieldOption("pressure");
    view.fieldLog = false;
    view.fieldMap = render::ColorMap::magma;
    view.fieldLow = 0.0;
    view.fieldHigh = 5.0;
    worker.send(command::SetView{view});
    const std::int64_t start = worker.frame().snapshot.step;
    worker.send(command::Step{600});
    ASSERT_TRUE(waitForFrame(worker, [&](const SimFrame& f) { return f.snapshot.step == start + 600 && f.snapshot.field; }));
    const auto& scale = worker.frame().snapshot.field->scale;
    EXPECT_EQ(scale.low, 0.0f);
    EXPECT_EQ(scale.high, 5.0f);
    EXPECT_EQ(scale.map, render::ColorMap::magma);
    EXPECT_FALSE(scale.log);
    EXPECT_EQ(scale.label, "pressure [m g / d]");
    EXPECT_GE(worker.frame().status.fieldSamples, 2);
}

}  // namespace
}  // namespace furrow::app

namespace furrow::app {
namespace {

/// A live turn and a depth change do not press grains past the overlap guard (issue 14 item 1): a long blade
/// (12 d) laid from 45 to 10 degrees into the bed and lowered 2 d deeper at the slider's largest lowering
/// speed, at the plow scenes' guard (1.0 of the smaller radius, as default.toml), runs through. The blade's
/// far end then moves at most at safeBladeSpeed (turn rate times length), and the lowering speed is held to it.
TEST(SimWorker, TurnsAndDepthChangesStayInsideTheOverlapGuard) {
    SimWorkerSettings settings;
    settings.scene = testing::smallPlowScene(300, 25.0, 12.0, 1.0);
    ASSERT_EQ(settings.scene.numerics.maxOverlapFraction, 1.0);
    settings.scene.plow.speed = 1.0;
    settings.scene.plow.loweringSpeed = 2.0;
    // Driven by exact steps from a paused start, so the turn begins at the same step on any machine (a
    // free-running worker would take the command at a step that depends on the machine's load).
    settings.startPaused = true;
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::paused; }));
    // Advances in chunks of exact steps until done(frame) or a failure; false if it never gets there.
    const auto stepUntil = [&worker](auto done) {
        for (int chunk = 0; chunk < 2000; ++chunk) {
            if (worker.frame().status.phase == SimPhase::failed || done(worker.frame())) return true;
            const std::int64_t target = worker.frame().snapshot.step + 500;
            worker.send(command::Step{500});
            if (!waitForFrame(worker, [target](const SimFrame& f) {
                    return f.status.phase == SimPhase::failed || (f.snapshot.step == target && f.status.phase == SimPhase::paused);
                }))
                return false;
        }
        return false;
    };
    ASSERT_TRUE(stepUntil([](const SimFrame& f) { return f.status.plowAtDepth; }));
    ASSERT_NE(worker.frame().status.phase, SimPhase::failed) << worker.frame().status.message;
    const SimStatus& st = worker.frame().status;
    EXPECT_LE(st.bladeTurnRate * std::numbers::pi / 180 * 12.0, st.safeBladeSpeed * (1 + 1e-12));
    EXPECT_GT(st.bladeTurnRate, 0.0);
    PlowControls plow = st.plow;
    plow.angleOfAttack = 10.0;
    plow.tipDepth = 3.0;
    plow.loweringSpeed = 2.0;
    worker.send(command::SetPlow{plow});
    ASSERT_TRUE(stepUntil([](const SimFrame& f) {
        return f.status.scene.plow.angleOfAttack == 10.0 && f.status.scene.plow.tipDepth == 3.0 && f.status.plowAtDepth;
    }));
    EXPECT_NE(worker.frame().status.phase, SimPhase::failed) << worker.frame().status.message;
    EXPECT_LE(worker.frame().status.scene.plow.loweringSpeed, worker.frame().status.safeBladeSpeed * (1 + 1e-12));
}

}  // namespace
}  // namespace furrow::app

namespace furrow::app {
namespace {

/// Turns a 20 d blade, plowing at depth, from 45 down to 10 degrees at `rate` (degrees per unit time, a
/// little every 20 steps as the worker does); true if the overlap guard stopped the run.
bool layBladeIntoTheBed(double rate, double& turnRate) {
    SceneParams scene = testing::smallPlowScene(600, 50.0, 20.0, 1.0);
    scene.plow.speed = 1.0;
    scene.plow.loweringSpeed = 2.0;
    World world(scene);
    world.prepareBed();
    world.placePlow();
    while (world.state().plow.phase == PlowPhase::lowering) world.step(100);
    turnRate = rate > 0 ? rate : bladeTurnRate(world.model());
    try {
        for (double angle = 45.0; angle > 10.0;) {
            angle = std::max(10.0, angle - turnRate * 20 * world.model().timeStep);
            world.setAngleOfAttack(angle);
            world.step(20);
        }
        world.step(2000);
    } catch (const BlowUpError&) {
        return true;
    }
    return false;
}

// Issue 14 item 1: a 20 d blade turns slower than kMaxBladeTurnRate, its far end at safeBladeSpeed, and
// laying it from 45 to 10 degrees into the bed at that rate runs through. (At the full 20 degrees per unit
// time this scene also ran through: the bound is a guarantee from the impact overlap, not a repair of a
// failure this test reproduces.)
TEST(SimWorker, ALongBladeTurnsSlowlyEnoughForTheOverlapGuard) {
    double rate = 0;
    // What the app did before the fix: a typed angle applied at once (the blade jumps from 45 to 10 degrees
    // in one step, laid into the bed). The guard stops that run.
    double instant = 0;
    EXPECT_TRUE(layBladeIntoTheBed(1e12, instant));
    EXPECT_FALSE(layBladeIntoTheBed(0, rate));
    EXPECT_LT(rate, kMaxBladeTurnRate);
    EXPECT_GT(rate, 0.0);
}

}  // namespace
}  // namespace furrow::app
