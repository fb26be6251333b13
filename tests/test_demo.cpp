// furrow tests — the teaching demos' readouts (app/demo.h) on the shipped scenes, against the engine's
// analytic values: a two-disk collision's restitution and contact time (analyzeCollision), a sliding
// disk's rolling speed (rollingSpeed: 2/3 v0), a pyramid that spreads under regularized Coulomb friction
// and stands with the tangential spring; the camera keeps a demo's grains in view; the worker opens a
// demo paused, in slow motion (issue 14 item 6).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>

#include "demo.h"
#include "furrow/contact_law.h"
#include "scene_file.h"
#include "sim_worker.h"
#include "sim_worker_support.h"
#include "snapshot.h"
#include "test_support.h"

namespace furrow::app {
namespace {

using namespace std::chrono_literals;

Scene shippedScene(const std::string& name) { return loadSceneFile(std::string(FURROW_SOURCE_DIR) + "/assets/scenes/" + name); }

/// A world on the scene's listed grains, stepped to time with a tracker watching every step.
struct DemoRun {
    World world;
    DemoTracker tracker;
    explicit DemoRun(const SceneParams& scene) : world(prepared(scene)), tracker(world) {}
    static World prepared(const SceneParams& scene) {
        World w(scene);
        w.prepareBed();
        w.placePlow();
        return w;
    }
    void runTo(double time) {
        while (world.state().time < time) {
            world.step(1);
            tracker.observe(world, world.state().step % 10 == 0);
        }
    }
};

bool inView(const render::Camera& camera, double aspect, double x, double y, double radius) {
    const double halfWidth = camera.width / 2, halfHeight = camera.width / aspect / 2;
    return x - radius >= camera.centerX - halfWidth && x + radius <= camera.centerX + halfWidth &&
           y - radius >= camera.centerY - halfHeight && y + radius <= camera.centerY + halfHeight;
}

// The collision of the shipped scene: e and the contact time as the engine's analytic pair gives them
// (0.5 %: the integrator's O(omega dt) at dt = tau / 100, as test_collision.cpp), and e is the 0.8 the
// scene asks for (its disks weigh m̄: listed grains, issue 14 item 19).
TEST(DemoTracker, CollisionMeasuresTheAnalyticRestitutionAndContactTime) {
    const Scene scene = shippedScene("two_disk_collision.toml");
    ASSERT_EQ(demoKindOf(scene.params), DemoKind::collision);
    DemoRun run(scene.params);
    const DemoReadout& d = run.tracker.readout();
    EXPECT_NEAR(d.analyticRestitution, 0.8, 1e-9);
    EXPECT_TRUE(std::isnan(d.measuredRestitution));
    // Far from the contact: no slow motion.
    EXPECT_TRUE(std::isinf(run.tracker.slowMotionLimit()));
    bool slowedInContact = false;
    while (run.world.state().time < scene.run.totalTime) {
        run.runTo(run.world.state().time + 1e-3);
        if (d.inContact) slowedInContact = run.tracker.slowMotionLimit() == d.analyticContactTime / 2;
    }
    EXPECT_TRUE(slowedInContact);
    EXPECT_NEAR(d.approachSpeed, 2.0, 1e-12);
    EXPECT_LT(std::fabs(d.measuredRestitution / d.analyticRestitution - 1), 0.005) << d.measuredRestitution;
    EXPECT_LT(std::fabs(d.measuredContactTime / d.analyticContactTime - 1), 0.005) << d.measuredContactTime;
    EXPECT_NEAR(d.separationSpeed, d.measuredRestitution * d.approachSpeed, 1e-12);
    // The plot has the contact, step by step (about 100 steps at dt = tau / 100).
    int inContact = 0;
    for (double overlap : d.second) inContact += overlap > 0 ? 1 : 0;
    EXPECT_GT(inContact, 80);
    // Both disks stay in the camera's view.
    const double aspect = 16.0 / 9.0;
    const auto camera = render::defaultCamera(run.world, aspect);
    const State& s = run.world.state();
    for (int i = 0; i < 2; ++i) EXPECT_TRUE(inView(camera, aspect, s.x[i], s.y[i], s.radius[i])) << "disk " << i;
}

// The sliding disk rolls at rollingSpeed(v0, 0, r) = 2/3 v0 (within 0.5 %; regularized Coulomb friction
// leaves a slip of F_t / gamma_t, nothing once rolling), from about v0 / (3 mu g) on, and stays in view.
TEST(DemoTracker, SlidingDiskRollsAtThePredictedSpeedAndStaysInView) {
    const Scene scene = shippedScene("sliding_disk.toml");
    ASSERT_EQ(demoKindOf(scene.params), DemoKind::rolling);
    DemoRun run(scene.params);
    const DemoReadout& d = run.tracker.readout();
    EXPECT_DOUBLE_EQ(d.predictedRollingSpeed, rollingSpeed(3.0, 0.0, 0.5));
    EXPECT_NEAR(d.predictedRollingSpeed, 2.0, 1e-12);
    run.runTo(scene.run.totalTime);
    EXPECT_LT(std::fabs(d.speed / d.predictedRollingSpeed - 1), 0.005) << d.speed;
    EXPECT_LT(std::fabs(d.rimSpeed / d.predictedRollingSpeed - 1), 0.005) << d.rimSpeed;
    const double slidingTime = 3.0 / (3 * scene.params.material.friction * scene.params.domain.gravity);
    ASSERT_FALSE(std::isnan(d.rollingTime));
    EXPECT_NEAR(d.rollingTime, slidingTime, 0.1 * slidingTime);
    const double aspect = 16.0 / 9.0;
    const auto camera = render::defaultCamera(run.world, aspect);
    const State& s = run.world.state();
    EXPECT_TRUE(inView(camera, aspect, s.x[0], s.y[0], s.radius[0]));
    EXPECT_LT(camera.centerY - camera.width / aspect / 2, -0.5) << "the floor under the disk is in view";
    EXPECT_LT(camera.width, 20.0) << "the view frames the disk, not the whole 40 d period";
}

// The pyramid spreads and sinks under regularized Coulomb friction (it has no static friction) and stands
// with the tangential spring: the readouts see both.
TEST(DemoTracker, PyramidSpreadsWithoutStaticFrictionAndStandsWithTheSpring) {
    const Scene creeping = shippedScene("pyramid.toml"), holding = shippedScene("pyramid_spring.toml");
    ASSERT_EQ(demoKindOf(creeping.params), DemoKind::pile);
    DemoRun a(creeping.params), b(holding.params);
    EXPECT_NEAR(a.tracker.readout().initialWidth, 2.0, 1e-9);
    EXPECT_NEAR(a.tracker.readout().initialHeight, 1.8661, 1e-9);
    a.runTo(20.0), b.runTo(20.0);
    const DemoReadout& da = a.tracker.readout();
    const DemoReadout& db = b.tracker.readout();
    EXPECT_GT(da.width - da.initialWidth, 0.5);
    EXPECT_LT(da.height, 1.1) << "the top disk fell between the others";
    EXPECT_LT(std::fabs(db.width - db.initialWidth), 1e-3);
    EXPECT_NEAR(db.height, db.initialHeight, 1e-3);
    EXPECT_FALSE(da.time.empty());
    EXPECT_EQ(da.time.size(), da.first.size());
}

DemoKind kindOf(const char* name) { return demoKindOf(shippedScene(name).params); }

TEST(DemoKind, ComesFromTheSceneShape) {
    EXPECT_EQ(kindOf("default.toml"), DemoKind::none);
    EXPECT_EQ(kindOf("two_disk_collision.toml"), DemoKind::collision);
    EXPECT_EQ(kindOf("sliding_disk.toml"), DemoKind::rolling);
    EXPECT_EQ(kindOf("pyramid_spring.toml"), DemoKind::pile);
    EXPECT_EQ(kindOf("heap.toml"), DemoKind::pile);
}

using testing::waitForFrame;

// A demo opens paused at its slow-motion speed with its own readouts; a plow scene loaded next runs as
// fast as it can; a demo loaded after it opens paused again.
TEST(SimWorker, DemoOpensPausedInSlowMotionWithItsReadouts) {
    SimWorkerSettings settings;
    settings.scene = shippedScene("two_disk_collision.toml").params;
    SimWorker worker(settings);
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase != SimPhase::preparing; }));
    EXPECT_EQ(worker.frame().status.phase, SimPhase::paused);
    EXPECT_EQ(worker.frame().status.speedLimit, demoSpeedLimit(DemoKind::collision));
    EXPECT_GT(demoSpeedLimit(DemoKind::collision), 0.0);
    EXPECT_EQ(worker.frame().demo.kind, DemoKind::collision);
    EXPECT_NEAR(worker.frame().demo.analyticRestitution, 0.8, 1e-9);
    // Paused means paused: the time does not move.
    const double t = worker.frame().snapshot.time;
    std::this_thread::sleep_for(100ms);
    worker.fetch();
    EXPECT_EQ(worker.frame().snapshot.time, t);

    SceneParams plow = testing::smallPlowScene(150, 20.0, 5.0, 1.0);
    plow.numerics.threads = 1;
    worker.send(command::NewScene{plow, std::nullopt});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.status.phase == SimPhase::running; }));
    EXPECT_EQ(worker.frame().status.speedLimit, 0.0);
    EXPECT_EQ(worker.frame().demo.kind, DemoKind::none);

    worker.send(command::NewScene{shippedScene("sliding_disk.toml").params, std::nullopt});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.demo.kind == DemoKind::rolling; }));
    EXPECT_EQ(worker.frame().status.phase, SimPhase::paused);
    EXPECT_EQ(worker.frame().status.speedLimit, demoSpeedLimit(DemoKind::rolling));
    // Stepping measures: the readout follows the disk.
    worker.send(command::Step{200});
    ASSERT_TRUE(waitForFrame(worker, [](const SimFrame& f) { return f.snapshot.step >= 200 && f.status.phase == SimPhase::paused; }));
    EXPECT_LT(worker.frame().demo.speed, 3.0);
    EXPECT_GT(worker.frame().demo.rimSpeed, 0.0);
}

}  // namespace
}  // namespace furrow::app
