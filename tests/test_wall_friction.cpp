// furrow tests — a disk launched sliding on the flat wall ends rolling (rigid-body friction result).
#include <gtest/gtest.h>

#include <algorithm>

#include "accuracy.h"
#include "test_support.h"

namespace furrow {
namespace {

using testing::relativeError;

struct SlidingResult {
    double vx = 0, spin = 0, y = 0;
    double frictionalDissipation = 0, collisionalDissipation = 0, energyResidual = 0;
    double mass = 0;
};

SlidingResult slideToRolling(TangentialModel model, double v0) {
    SceneParams scene;
    scene.name = "sliding disk";
    scene.domain.length = 20.0;
    scene.domain.floor = FloorKind::flatWall;
    scene.domain.gravity = 1.0;
    scene.plow.enabled = false;
    scene.material.tangentialModel = model;
    const double r = 0.5;
    // One listed grain: it has the mean mass m̄ whatever grains.polydispersity says (grainDensity).
    scene.grains.explicitGrains = {ExplicitGrain{5.0, r, r, v0, 0.0, 0.0}};
    const double mass = diskMass(grainDensity(scene.grains), r);
    const double kn = normalStiffness(scene.material.stiffness, r);  // wall: 1/r = 1/r_i
    // Started at its equilibrium overlap, so it does not bounce.
    scene.grains.explicitGrains = {ExplicitGrain{5.0, r - mass * scene.domain.gravity / kn, r, v0, 0.0, 0.0}};
    World world(scene);
    world.prepareBed();
    // Sliding lasts v0 / (3 mu g) = 2.2 for v0 = 2; run twice that.
    const double slidingTime = v0 / (3.0 * scene.material.friction * scene.domain.gravity);
    world.step(static_cast<std::int64_t>(2.0 * slidingTime / world.model().timeStep));
    const State& s = world.state();
    const auto& o = world.observables();
    return {s.vx[0], s.spin[0], s.y[0], o.frictionalDissipation, o.collisionalDissipation, o.energyResidual, mass};
}

class SlidingDisk : public ::testing::TestWithParam<TangentialModel> {};

// A disk (I = m r^2 / 2) sliding at v0 without spin: friction brakes it and spins it up until it rolls.
// Angular momentum about the contact point is conserved: m v0 r = m v r + I v / r, so v = 2/3 v0 and the
// frictional loss is 1/3 of ½ m v0². Tolerance 1 % on both; rolling means slip v + r w within 1e-3 v0.
TEST_P(SlidingDisk, EndsRollingAtTwoThirdsSpeed) {
    const double v0 = 2.0;
    const auto result = slideToRolling(GetParam(), v0);
    const double r = 0.5;
    EXPECT_LT(relativeError(result.vx, 2.0 / 3.0 * v0), 0.01) << "final vx = " << result.vx;
    EXPECT_LT(std::fabs(result.vx + r * result.spin), 1e-3 * v0) << "still slipping: spin = " << result.spin;
    const double rigidLoss = (1.0 / 3.0) * 0.5 * result.mass * v0 * v0;
    EXPECT_LT(relativeError(result.frictionalDissipation, rigidLoss), 0.01)
        << "frictional dissipation " << result.frictionalDissipation << ", rigid-body value " << rigidLoss;
    // It stayed on the wall at the equilibrium overlap: almost nothing dissipated in the normal direction.
    EXPECT_LT(std::fabs(result.collisionalDissipation), 1e-3 * rigidLoss);
    EXPECT_NEAR(result.y, r, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Models, SlidingDisk,
                         ::testing::Values(TangentialModel::regularizedCoulomb, TangentialModel::spring),
                         [](const ::testing::TestParamInfo<TangentialModel>& param) {
                             return param.param == TangentialModel::spring ? std::string("Spring")
                                                                           : std::string("RegularizedCoulomb");
                         });

/// The three-disk pyramid (assets/scenes/pyramid.toml, pyramid_spring.toml, as `furrow accuracy
/// --stability`'s creep figure runs them: furrow::pyramidScene): with mu = 0.3 above the static minimum
/// 2 - sqrt 3 = 0.27 the tangential spring holds it (the top disk stays within 1e-3 d of its height over
/// 20 time units), while regularized Coulomb friction, which has no static friction, lets the bottom
/// disks creep apart and the top one fall (below 1 d, from 1.366 d).
double pyramidTopHeight(TangentialModel model, double time) {
    World world(pyramidScene(model));
    world.prepareBed();
    world.step(static_cast<std::int64_t>(time / world.model().timeStep));
    const State& s = world.state();
    return std::max({s.y[0], s.y[1], s.y[2]});
}

TEST(WallFriction, ThreeDiskPyramidStandsOnTheSpringAndCreepsDownWithout) {
    EXPECT_NEAR(pyramidTopHeight(TangentialModel::spring, 20.0), 1.3661, 1e-3);
    EXPECT_LT(pyramidTopHeight(TangentialModel::regularizedCoulomb, 20.0), 1.0);
}

}  // namespace
}  // namespace furrow
