// furrow tests — the periodic boundary in x is invisible to a collision.
#include <gtest/gtest.h>

#include "test_support.h"

namespace furrow {
namespace {

using testing::measureCollision;
using testing::MeasuredCollision;
using testing::twoDiskScene;

struct PairSetup {
    double r0, r1;        ///< radii of grain 0 (on the right) and grain 1 (on the left)
    double separation;    ///< initial centre distance along x
    double offsetY;       ///< grain 1 is this much higher (0: head-on)
    double drift;         ///< common x velocity added to both (0: centre of mass at rest)
    double friction;
};

/// Grain 0 at x0 moving -x, grain 1 at x0 - separation (mod L) moving +x, relative speed 2.
SceneParams pairAt(double x0, const PairSetup& setup, double length) {
    SceneParams scene = twoDiskScene(length);
    scene.material.restitution = 0.8;
    scene.material.friction = setup.friction;
    const double L = scene.domain.length;
    double x1 = x0 - setup.separation;
    x1 -= L * std::floor(x1 / L);
    scene.grains.explicitGrains = {ExplicitGrain{x0, 5.0, setup.r0, setup.drift - 1.0, 0.0, 0.0},
                                   ExplicitGrain{x1, 5.0 + setup.offsetY, setup.r1, setup.drift + 1.0, 0.0, 0.0}};
    return scene;
}

void expectSameCollision(const MeasuredCollision& a, const MeasuredCollision& b, double tolerance, double shift,
                         double L) {
    ASSERT_EQ(a.contacts, 1);
    ASSERT_EQ(b.contacts, 1);
    EXPECT_NEAR(a.restitution, b.restitution, tolerance * std::fabs(b.restitution));
    EXPECT_NEAR(a.duration, b.duration, tolerance * b.duration);
    for (const auto& [va, vb] : {std::pair{a.finalVx0, b.finalVx0}, std::pair{a.finalVy0, b.finalVy0},
                                 std::pair{a.finalVx1, b.finalVx1}, std::pair{a.finalVy1, b.finalVy1}})
        EXPECT_NEAR(va, vb, tolerance * std::max(std::fabs(vb), 1.0));
    auto wrappedDifference = [&](double xa, double xb) {
        const double d = xb - xa - shift;
        return d - L * std::nearbyint(d / L);
    };
    EXPECT_NEAR(wrappedDifference(a.finalX0, b.finalX0), 0.0, tolerance * L);
    EXPECT_NEAR(wrappedDifference(a.finalX1, b.finalX1), 0.0, tolerance * L);
}

// Head-on, frictionless, centre of mass at rest: disks at x = 0.6 and L - 0.6 close a gap of 0.2 and
// collide across x = 0. Restitution, duration, final velocities and positions agree with the same
// collision in the middle of the box to 1e-12 relative.
// Why the box is small (L = 4.5, just above the three-cell minimum): the only difference between the two
// runs is the rounding of absolute coordinates, ulp(x) per step in x_i - x_j and x += v dt, against an
// overlap of only ~0.014. That floor grows with L (measured: ~4e-14 at L = 4.5, ~1.6e-11 at L = 20,
// ~5e-11 at L = 80, random sign), so 1e-12 is meaningful only in a small box. A periodic-image bug
// would show at O(1).
TEST(PeriodicBoundary, HeadOnCollisionAcrossBoundaryMatchesMiddle) {
    const double L = 4.5;
    for (const PairSetup setup : {PairSetup{0.5, 0.5, 1.2, 0.0, 0.0, 0.0}, PairSetup{0.4, 0.6, 1.2, 0.0, 0.0, 0.0}}) {
        const SceneParams throughScene = pairAt(0.6, setup, L), middleScene = pairAt(0.6 + L / 2, setup, L);
        World through(throughScene), middle(middleScene);
        through.prepareBed();
        middle.prepareBed();
        const auto a = measureCollision(through, 20000, 200);
        const auto b = measureCollision(middle, 20000, 200);
        expectSameCollision(a, b, 1e-12, L / 2, L);
        EXPECT_NEAR(a.restitution, testing::analyticPair(through, setup.r0, setup.r1).restitution, 0.005);
    }
}

// Oblique, with friction and a common drift of +3, so grain 1 (starting at L - 0.5) crosses x = L
// during the contact and both disks spin. Positions move by 3 dt per step, so the rounding of
// x += v dt differs between x ~ 0 / L and x ~ L/2 by ~1e-15 per step and accumulates linearly over the
// ~550 steps of approach to ~1e-12 of position, ~1e-11 of the overlap (see above); the tolerance is
// 1e-10 relative.
TEST(PeriodicBoundary, ObliqueDriftingCollisionThroughBoundaryMatchesMiddle) {
    const PairSetup setup{0.4, 0.6, 1.2, 0.3, 3.0, 0.3};
    const SceneParams throughScene = pairAt(0.7, setup, 20.0), middleScene = pairAt(10.7, setup, 20.0);
    World through(throughScene), middle(middleScene);
    through.prepareBed();
    middle.prepareBed();
    const auto a = measureCollision(through, 20000, 400);
    const auto b = measureCollision(middle, 20000, 400);
    expectSameCollision(a, b, 1e-10, 10.0, throughScene.domain.length);
    // Grain 1 really went through the boundary, and friction made the disks spin.
    EXPECT_LT(a.finalX1, throughScene.domain.length / 2);
    const State& s = through.state();
    EXPECT_GT(std::fabs(s.spin[testing::indexOfGrain(s, 0)]), 0.01);
}

}  // namespace
}  // namespace furrow
