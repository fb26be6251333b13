// furrow tests — two-disk head-on collisions against the analytic spring-dashpot solution
// (contact_law.h, analyzeCollision) and energy conservation without damping.
#include <gtest/gtest.h>

#include "test_support.h"

namespace furrow {
namespace {

using testing::analyticPair;
using testing::measureCollision;
using testing::relativeError;
using testing::twoDiskScene;

/// Two disks on the x axis, a gap of 0.05 apart, approaching at relative speed 2.
SceneParams headOn(double r1, double r2) {
    SceneParams scene = twoDiskScene();
    const double centre = 10.0, gap = 0.05;
    scene.grains.explicitGrains = {ExplicitGrain{centre - r1 - gap / 2, 5.0, r1, 1.0, 0.0, 0.0},
                                   ExplicitGrain{centre + r2 + gap / 2, 5.0, r2, -1.0, 0.0, 0.0}};
    return scene;
}

struct HeadOnCase {
    const char* name;
    double r1, r2;
    bool literalEta;  ///< eta = 7.085 (the paper's literal value) instead of restitution = 0.8
};

class HeadOnCollision : public ::testing::TestWithParam<HeadOnCase> {};

// Restitution (separation / approach speed) and contact duration (time with geometric overlap) match
// analyzeCollision for the pair within 0.5 %. The discrepancy expected from the integrator is O(omega dt)
// with the half-step damping velocity, about 0.2 % at dt = tau / 100.
TEST_P(HeadOnCollision, MatchesAnalyticPair) {
    const HeadOnCase& c = GetParam();
    SceneParams scene = headOn(c.r1, c.r2);
    if (c.literalEta) scene.material.eta = 7.085;
    else scene.material.restitution = 0.8;
    World world(scene);
    world.prepareBed();
    const PairCollision expected = analyticPair(world, c.r1, c.r2);
    const auto measured = measureCollision(world);
    EXPECT_EQ(measured.contacts, 1);
    EXPECT_NEAR(measured.approachSpeed, 2.0, 1e-12);
    EXPECT_LT(relativeError(measured.restitution, expected.restitution), 0.005)
        << "measured e = " << measured.restitution << ", analytic " << expected.restitution;
    EXPECT_LT(relativeError(measured.duration, expected.contactDuration), 0.005)
        << "measured duration " << measured.duration << ", analytic " << expected.contactDuration;
    // Frictionless and head-on: nothing leaves the x axis, nothing spins.
    EXPECT_EQ(measured.finalVy0, 0.0);
    EXPECT_EQ(measured.finalVy1, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Pairs, HeadOnCollision,
                         ::testing::Values(HeadOnCase{"EqualRestitution", 0.5, 0.5, false},
                                           HeadOnCase{"UnequalRestitution", 0.4, 0.6, false},
                                           HeadOnCase{"EqualLiteralEta", 0.5, 0.5, true},
                                           HeadOnCase{"UnequalLiteralEta", 0.4, 0.6, true}),
                         [](const ::testing::TestParamInfo<HeadOnCase>& param) { return std::string(param.param.name); });

// Momentum is conserved to rounding in every collision (the pair forces are equal and opposite).
TEST(TwoDiskCollision, ConservesMomentum) {
    SceneParams scene = headOn(0.4, 0.6);
    scene.material.restitution = 0.8;
    World world(scene);
    world.prepareBed();
    const double m0 = world.model().density * std::numbers::pi * 0.16, m1 = world.model().density * std::numbers::pi * 0.36;
    const double before = m0 * 1.0 + m1 * -1.0;
    const auto measured = measureCollision(world);
    // Tolerance: a few ulps of the momenta involved.
    EXPECT_NEAR(m0 * measured.finalVx0 + m1 * measured.finalVx1, before, 1e-13);
}

// With eta = 0 and no friction the collision is elastic: e = 1 within 0.5 %, and the energy from the
// observables (kinetic + elastic) is conserved. Velocity Verlet conserves a shadow energy: the measured
// one oscillates by O((omega dt)^2); the tolerance is (omega dt)^2 / 2 relative (omega dt = 0.032 here).
TEST(TwoDiskCollision, ElasticConservesEnergy) {
    for (const auto& [r1, r2] : {std::pair{0.5, 0.5}, std::pair{0.4, 0.6}}) {
        SceneParams scene = headOn(r1, r2);
        scene.material.eta = 0.0;
        World world(scene);
        world.prepareBed();
        EXPECT_EQ(world.model().eta, 0.0);
        const PairCollision expected = analyticPair(world, r1, r2);
        ASSERT_DOUBLE_EQ(expected.restitution, 1.0);
        const double omegaDt = expected.naturalFrequency * world.model().timeStep;
        const auto measured = measureCollision(world);
        EXPECT_LT(relativeError(measured.restitution, 1.0), 0.005) << "r = " << r1 << ", " << r2;
        EXPECT_LT(relativeError(measured.duration, expected.contactDuration), 0.005);
        EXPECT_LT(measured.maxEnergyDeviation, 0.5 * omegaDt * omegaDt) << "r = " << r1 << ", " << r2;
        EXPECT_LT(std::fabs(measured.finalEnergyDeviation), 0.5 * omegaDt * omegaDt);
        EXPECT_EQ(world.observables().collisionalDissipation, 0.0);
        EXPECT_EQ(world.observables().frictionalDissipation, 0.0);
    }
}

// Listed grains weigh m̄ on average over the list, whatever grains.polydispersity (which describes a
// prepared bed's diameters) says: two r = 0.5 disks with the default p = 0.2 weigh 1 each (they weighed
// 1 / (1 + p^2 / 3) = 0.987 when the bed's rule was used), so the two-disk scene bounces at exactly the
// restitution it asks for (issue 14 item 19). Masses ∝ area: a 0.4 and a 0.6 disk keep their ratio.
TEST(TwoDiskCollision, ListedGrainsHaveTheMeanMassAndTheRequestedRestitution) {
    SceneParams scene = headOn(0.5, 0.5);
    ASSERT_EQ(scene.grains.polydispersity, 0.2);
    scene.material.restitution = 0.8;
    World world(scene);
    world.prepareBed();
    EXPECT_NEAR(world.model().density * std::numbers::pi * 0.25, 1.0, 1e-15);
    EXPECT_NEAR(analyticPair(world, 0.5, 0.5).restitution, 0.8, 1e-9);
    const auto measured = measureCollision(world);
    EXPECT_LT(relativeError(measured.restitution, 0.8), 0.005) << "measured e = " << measured.restitution;

    const World unequal(headOn(0.4, 0.6));
    const double m0 = unequal.model().density * std::numbers::pi * 0.16, m1 = unequal.model().density * std::numbers::pi * 0.36;
    EXPECT_NEAR(0.5 * (m0 + m1), 1.0, 1e-15);
    EXPECT_NEAR(m1 / m0, 0.36 / 0.16, 1e-12);
    // A prepared bed keeps the mean over its diameter distribution.
    SceneParams bed = twoDiskScene();
    EXPECT_EQ(grainDensity(bed.grains), materialDensity(bed.grains.polydispersity));
}

// restitution = 0.8 means: two mean disks collide with e = 0.8, clipping of F_n at zero included
// (MODEL.md, "The restitution discrepancy"). The mean disk has d = 1 and mass m̄ = 1, which with the
// mass-from-area rule is the r = 0.5 disk of a monodisperse bed (p = 0; with p = 0.2 the d = 1 disk
// has mass 1 / (1 + p^2 / 3) = 0.987). Tolerance 0.5 %.
TEST(TwoDiskCollision, MeanDisksHaveRequestedRestitution) {
    SceneParams scene = headOn(0.5, 0.5);
    scene.grains.polydispersity = 0.0;
    scene.material.restitution = 0.8;
    World world(scene);
    world.prepareBed();
    ASSERT_DOUBLE_EQ(grainMass(0.5, 0.0), 1.0);
    // The paper's eta = 7.085 gives e = 0.854 for this pair; the unclipped formula needs sqrt(2) 7.085 =
    // 10.02 for e = 0.8, and the clipping of F_n (no attraction at the end of the contact raises e) more.
    EXPECT_GT(world.model().eta, std::sqrt(2.0) * 7.085);
    EXPECT_LT(world.model().eta, 11.0);
    const auto measured = measureCollision(world);
    EXPECT_LT(relativeError(measured.restitution, 0.8), 0.005) << "measured e = " << measured.restitution;
    // The unclipped formula would give a different e: the derivation must include the clipping.
    const PairCollision analytic = analyticPair(world, 0.5, 0.5);
    EXPECT_NEAR(analytic.restitution, 0.8, 1e-9);
    EXPECT_GT(std::fabs(analytic.unclippedRestitution - 0.8), 0.005);
}

}  // namespace
}  // namespace furrow
