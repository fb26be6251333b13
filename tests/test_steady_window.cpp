// The steady-state window of a run (io/summary.h on the analysis library): it must wait for the plowed
// mass, not only for lift and drag (issue 13: the mound's growth inside the window made M low and
// mu_eff high).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "furrow/analysis/statistics.h"
#include "summary.h"
#include "timeseries.h"

namespace furrow {
namespace {

/// A synthetic run: the tip is lowered until tDepth, lift and drag are steady (noisy constants) from
/// then on, and the plowed mass still grows towards its plateau with time constant tau.
Series growingMassRun(double tDepth, double tau, double plateau, double total, double spacing) {
    Series series;
    std::mt19937_64 random(7);
    std::normal_distribution<double> noise(0.0, 1.0);
    std::int64_t step = 0;
    for (double t = 0; t <= total + 1e-9; t += spacing, step += 10) {
        Observables o;
        o.time = t;
        o.step = step;
        const bool atDepth = t >= tDepth;
        o.plowAtDepth = atDepth;
        o.plowTipY = atDepth ? 10.0 : 10.0 + 0.25 * (tDepth - t);
        o.liftForce = 40 + 2 * noise(random);
        o.dragForce = 60 + 3 * noise(random);
        const double mass = atDepth ? plateau * (1 - std::exp(-(t - tDepth) / tau)) : 0.0;
        o.plowedMassArea = mass + 1.5 * noise(random);
        o.plowedMassMomentum = o.plowedMassArea;
        o.plowedMassGeometric = o.plowedMassArea;
        series.add(o);
    }
    return series;
}

Scene plowScene(double length, double speed) {
    Scene scene;
    scene.params.plow.enabled = true;
    scene.params.domain.length = length;
    scene.params.plow.speed = speed;
    return scene;
}

// Default-scene-like numbers: depth at t = 12, a lap of L / v = 100 / 4 = 25, the mound filling with
// a time constant of 6 (lift and drag settle at once). The window must start after the lap and the
// mass's own transient, so that M averages to its plateau within 2 %.
TEST(SteadyWindow, WaitsForAPlowedMassThatIsStillGrowing) {
    const double plateau = 100, tDepth = 12, tau = 6, total = 60, spacing = 0.03;
    const Series series = growingMassRun(tDepth, tau, plateau, total, spacing);
    const Scene scene = plowScene(100, 4);
    const SteadyWindow window = steadyWindow(scene, series);
    ASSERT_TRUE(window.valid());
    const auto& time = series.column("time");
    EXPECT_GE(time[window.begin], tDepth + 25 - 1e-9);  // at least one lap of the bed after depth
    const auto mass = blockAverage(slice(series.column("plowed_mass_area"), window.begin, window.end), 10);
    EXPECT_NEAR(mass.mean, plateau, 0.02 * plateau) << "window from t = " << time[window.begin];
}

// The lap is a lower bound, not the whole rule: a mass still growing after the lap pushes the start later.
TEST(SteadyWindow, MassStationarityCanPushTheStartPastTheLap) {
    const double plateau = 100, tDepth = 5, tau = 12, total = 120, spacing = 0.05;
    const Series series = growingMassRun(tDepth, tau, plateau, total, spacing);
    const Scene scene = plowScene(20, 4);  // a lap of 5 only
    const SteadyWindow window = steadyWindow(scene, series);
    ASSERT_TRUE(window.valid());
    const auto& time = series.column("time");
    EXPECT_GT(time[window.begin], tDepth + 5 + tau);
    const auto mass = blockAverage(slice(series.column("plowed_mass_area"), window.begin, window.end), 10);
    EXPECT_NEAR(mass.mean, plateau, 0.02 * plateau);
}

}  // namespace
}  // namespace furrow
