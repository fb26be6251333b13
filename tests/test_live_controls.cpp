// furrow tests — live changes to the plow and the material between steps (the app's controls).
#include <gtest/gtest.h>

#include <cmath>

#include "test_support.h"

namespace furrow {
namespace {

SceneParams liveScene() {
    SceneParams scene = testing::smallPlowScene(300, 25.0, 6.0, 1.0);
    scene.plow.loweringSpeed = 2.0;
    return scene;
}

TEST(LiveControls, PlowSpeedAppliesAtTheNextStep) {
    World world(liveScene());
    world.prepareBed();
    world.placePlow();
    world.step(10);
    const double x0 = world.state().plow.tipX;
    world.setPlowSpeed(2.0);
    world.step(100);
    // Exactly 100 steps at the new speed (tolerance: rounding of the sum).
    EXPECT_NEAR(world.state().plow.tipX - x0, 2.0 * 100 * world.model().timeStep, 1e-9);
    EXPECT_THROW(world.setPlowSpeed(1e6), ParameterError);
    EXPECT_EQ(world.model().scene.plow.speed, 2.0);
}

TEST(LiveControls, ShallowerTipDepthRaisesThePlowThenHolds) {
    World world(liveScene());
    world.prepareBed();
    world.placePlow();
    while (world.state().plow.phase == PlowPhase::lowering) world.step(100);
    const double held = world.state().plow.tipY;
    world.setTipDepth(0.0);  // up to the surface
    EXPECT_GT(world.state().plow.velocityY, 0.0);
    while (world.state().plow.phase == PlowPhase::lowering) world.step(100);
    EXPECT_NEAR(world.state().plow.tipY, world.state().bedSurfaceHeight, 1e-12);
    EXPECT_GT(world.state().plow.tipY, held);
    EXPECT_EQ(world.state().plow.velocityY, 0.0);
}

TEST(LiveControls, AngleAndMaterialChangesKeepTheRunGoing) {
    World world(liveScene());
    world.prepareBed();
    world.placePlow();
    world.step(500);
    world.setAngleOfAttack(60.0);
    MaterialParams material = world.model().scene.material;
    material.friction = 0.5;
    world.setMaterial(material);
    EXPECT_EQ(world.model().scene.material.friction, 0.5);
    world.step(500);
    EXPECT_TRUE(std::isfinite(world.observables().dragForce));
    material.friction = -1.0;
    EXPECT_THROW(world.setMaterial(material), ParameterError);
    EXPECT_EQ(world.model().scene.material.friction, 0.5);  // unchanged by the refused value
    EXPECT_THROW(world.setAngleOfAttack(180.0), ParameterError);
    // A stiffer contact law shortens tau and so dt.
    const double dt = world.model().timeStep;
    material.friction = 0.5;
    material.stiffness = 4e4;
    world.setMaterial(material);
    EXPECT_NEAR(world.model().timeStep, dt / 2, 1e-12 * dt);
}

/// Switching the tangential model mid-run, both ways and back, keeps the run finite, and the spring
/// starts from zero stretch each time (no history from an earlier spring phase comes back).
TEST(LiveControls, TangentialModelSwitchesStartSpringsFromZero) {
    World world(liveScene());
    world.prepareBed();
    world.placePlow();
    world.step(300);
    MaterialParams material = world.model().scene.material;
    for (TangentialModel model : {TangentialModel::spring, TangentialModel::regularizedCoulomb, TangentialModel::spring}) {
        material.tangentialModel = model;
        world.setMaterial(material);
        if (model == TangentialModel::spring) {
            EXPECT_TRUE(world.captureState().contactHistory.empty());
        }
        world.step(300);
        EXPECT_TRUE(std::isfinite(world.observables().dragForce));
        EXPECT_TRUE(std::isfinite(world.observables().totalEnergy()));
        if (model == TangentialModel::spring) {
            EXPECT_FALSE(world.captureState().contactHistory.empty());
        }
    }
}

/// A new lowering speed applies to a move under way, and to the next one.
TEST(LiveControls, LoweringSpeedAppliesToTheMoveUnderWay) {
    World world(liveScene());
    world.prepareBed();
    world.placePlow();
    ASSERT_EQ(world.state().plow.phase, PlowPhase::lowering);
    world.setLoweringSpeed(0.5);
    EXPECT_EQ(world.state().plow.velocityY, -0.5);
    const double y0 = world.state().plow.tipY;
    world.step(10);
    EXPECT_NEAR(world.state().plow.tipY - y0, -0.5 * 10 * world.model().timeStep, 1e-9);
    EXPECT_THROW(world.setLoweringSpeed(0.0), ParameterError);
    EXPECT_EQ(world.model().scene.plow.loweringSpeed, 0.5);
}

}  // namespace
}  // namespace furrow
