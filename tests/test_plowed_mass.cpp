// furrow tests — the steady mound ahead of a 45° plow: forces and the plowed-mass estimates.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "test_support.h"

namespace furrow {
namespace {

/// Time averages over the steady window, and a printable time series for diagnosis.
struct SteadyMound {
    double lift = 0, drag = 0;
    double massArea = 0, massMomentum = 0;
    double excessMass = 0;        ///< mass in the plowed window minus the far field's mass per length
    double wakeSurface = 0;       ///< median column top of the far field (the plowed surface) minus tip height
    double aboveWakeMass = 0;     ///< grains ahead of the tip up to the toe with centre above the wake surface
    double averagingStart = 0, averagingEnd = 0;
    long samples = 0;
    std::string series;
};

// Scene: L = 80, 800 grains (bed ~9.5 d deep), tip 0.75 d below the surface, blade 16 d at 45°, v = 4.
// The plow scrapes a layer of about tipDepth + 1 d (the tip sweeps every grain whose top reaches it), so
// the steady mound holds ~140-170 m̄; with the avalanche angle (~25°) its crest is ~10 d above the tip
// (blade top 11.3 d) and its toe ~28 d ahead (< 0.35 L, where the profile's far-field window begins).
// The surface ahead has dropped to the plowed level after one rotation, L / v = 20; averages are taken
// over the next 10 time units (45 000 steps, sampled every 10; the forces fluctuate by ~100 %).
SteadyMound runSteadyMound() {
    SceneParams scene = testing::smallPlowScene(800, 80.0, 16.0, 0.75);
    scene.plow.loweringSpeed = 1.0;
    World world(scene);
    world.prepareBed();
    world.placePlow();
    const double L = scene.domain.length, v = scene.plow.speed, p = scene.grains.polydispersity;
    const State& s = world.state();
    const double lowering = (s.plow.tipY - s.plow.targetTipY) / scene.plow.loweringSpeed;
    SteadyMound r;
    r.averagingStart = lowering + L / v + 2.0;
    r.averagingEnd = r.averagingStart + 10.0;
    const double dt = world.model().timeStep;
    double nextRow = 0.0;
    char line[256];
    std::vector<double> tops;
    while (s.time < r.averagingEnd) {
        world.step(10);
        const Observables& o = world.observables();
        if (o.time >= nextRow) {
            std::snprintf(line, sizeof line, "  t %6.2f tipY %6.2f lift %7.1f drag %7.1f M_area %6.1f M_mom %6.1f toe %5.1f l %5.1f\n",
                          o.time, o.plowTipY, o.liftForce, o.dragForce, o.plowedMassArea, o.plowedMassMomentum,
                          o.moundToeDistance, o.contactLength);
            r.series += line;
            nextRow += 1.0;
        }
        if (o.time < r.averagingStart) continue;
        r.lift += o.liftForce;
        r.drag += o.dragForce;
        r.massArea += o.plowedMassArea;
        r.massMomentum += o.plowedMassMomentum;

        // Independent of the engine's estimates: in a statistically steady state moving at v, mass
        // conservation in the plow frame gives sum m v_x = v (M_total - m_far L): the momentum is v times the
        // mass in excess of the far field's mass per length (the plowed bed behind the plow). Far field:
        // [0.55 L, 0.95 L] ahead of the tip; window: [-3 d, 0.5 L] around the tip (the mound and the bed it
        // drags along ahead of its toe).
        const double windowBegin = -3.0, windowEnd = 0.5 * L, farBegin = 0.55 * L, farEnd = 0.95 * L;
        double window = 0, far = 0;
        const int columns = 40;
        tops.assign(columns, -1e300);
        for (int i = 0; i < s.grainCount; ++i) {
            const double m = grainMass(s.radius[i], p);
            double ahead = s.x[i] - s.plow.tipX;
            ahead -= L * std::floor(ahead / L);
            const double signedAhead = ahead > farEnd ? ahead - L : ahead;
            if (signedAhead >= windowBegin && signedAhead < windowEnd) window += m;
            if (ahead >= farBegin && ahead < farEnd) {
                far += m;
                const int c = std::min(columns - 1, static_cast<int>((ahead - farBegin) / (farEnd - farBegin) * columns));
                tops[c] = std::max(tops[c], s.y[i] + s.radius[i]);
            }
        }
        r.excessMass += window - far / (farEnd - farBegin) * (windowEnd - windowBegin);
        std::nth_element(tops.begin(), tops.begin() + columns / 2, tops.end());
        const double wake = tops[columns / 2];
        r.wakeSurface += wake - s.plow.tipY;
        double aboveWake = 0;
        for (int i = 0; i < s.grainCount; ++i) {
            double ahead = s.x[i] - s.plow.tipX;
            ahead -= L * std::floor(ahead / L);
            if (ahead <= s.moundToeDistance && s.y[i] > wake) aboveWake += grainMass(s.radius[i], p);
        }
        r.aboveWakeMass += aboveWake;
        ++r.samples;
    }
    const double n = static_cast<double>(r.samples);
    for (double* mean : {&r.lift, &r.drag, &r.massArea, &r.massMomentum, &r.excessMass, &r.wakeSurface, &r.aboveWakeMass})
        *mean /= n;
    std::snprintf(line, sizeof line,
                  "averages over t in [%.1f, %.1f] (%ld samples, dt %.3g): lift %.1f drag %.1f M_area %.1f M_mom %.1f; "
                  "excess mass %.1f; wake surface %.2f d below the tip; mass above the wake surface %.1f\n",
                  r.averagingStart, r.averagingEnd, r.samples, dt, r.lift, r.drag, r.massArea, r.massMomentum,
                  r.excessMass, -r.wakeSurface, r.aboveWakeMass);
    r.series += line;
    return r;
}

// At alpha = 45° the grains push the blade up and back: time-averaged lift and drag are positive (and,
// for a front face at 45° with little wall friction, of the same size: drag / lift in [0.8, 2]).
// The momentum estimate (1/v) sum m v_x equals the mass in excess of the plowed bed's mass per length
// (steady-state mass conservation in the plow frame, computed here from the grains), within 10 %.
TEST(PlowedMass, SteadyMoundPushesBladeUpAndBack) {
    const SteadyMound r = runSteadyMound();
    EXPECT_GT(r.lift, 0.0) << r.series;
    EXPECT_GT(r.drag, 0.0) << r.series;
    EXPECT_GT(r.drag / r.lift, 0.8) << r.series;
    EXPECT_LT(r.drag / r.lift, 2.0) << r.series;
    EXPECT_GT(r.massMomentum, 50.0) << "no mound formed\n" << r.series;
    EXPECT_LT(std::fabs(r.massMomentum / r.excessMass - 1.0), 0.10) << r.series;
}

// The area estimate (grains above the tip level between tip and toe) and the momentum estimate agree
// within 10 % (the paper: "All three methods gave the same results").
// History: until 393df19 they did not (M_area 135, M_mom 177 here). The area estimate counted grains
// above the geometric tip height, but the surface the mound slides on, the plowed surface the tip leaves,
// lies ~1-1.5 d lower (the 0.05 d tip disk sweeps away every grain whose top reaches it), so the
// mound's bottom layer was missed; the engine now counts above the measured plowed surface. The mass
// above the wake surface printed here is this test's own version of that count.
TEST(PlowedMass, AreaAndMomentumEstimatesAgree) {
    const SteadyMound r = runSteadyMound();
    ASSERT_GT(r.massMomentum, 50.0) << "no mound formed\n" << r.series;
    EXPECT_LT(std::fabs(r.massArea / r.massMomentum - 1.0), 0.10) << r.series;
}

}  // namespace
}  // namespace furrow
